# shellcheck shell=bash
# Sourced by the scripts that run es-train with defaults of their own. es-train refuses a flag given twice, so a
# default is kept only when the user's arguments do not set that flag themselves (as "--flag value" or
# "--flag=value"), and none is kept with --config or --resume, which bring their own settings.

# flag_given FLAG ARGS...: whether ARGS set FLAG.
flag_given() {
  local flag=$1 arg
  shift
  for arg in "$@"; do
    if [ "$arg" = "$flag" ] || [ "${arg%%=*}" = "$flag" ]; then return 0; fi
  done
  return 1
}

# merge_defaults DEFAULTS ARGS...: sets the array `merged` to the defaults kept (DEFAULTS names an array of
# flag-value pairs), then ARGS.
merge_defaults() {
  local -n pairs=$1
  shift
  merged=()
  if ! flag_given --config "$@" && ! flag_given --resume "$@"; then
    local i
    for ((i = 0; i < ${#pairs[@]}; i += 2)); do
      flag_given "${pairs[i]}" "$@" || merged+=("${pairs[i]}" "${pairs[i + 1]}")
    done
  fi
  merged+=("$@")
}
