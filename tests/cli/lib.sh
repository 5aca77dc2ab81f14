# Shared by the CLI tests: source it after setting program=<binary>. Counts failures; finish_checks exits with them.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

# expect_error NEEDLE ARGS...: non-zero exit (not a signal), exactly one stderr line, containing NEEDLE.
expect_error() {
  local needle=$1
  shift
  timeout 30 "$program" "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  local lines
  lines=$(grep -c . "$tmp/err")
  if [ $rc -eq 0 ] || [ $rc -ge 124 ] || [ "$lines" -ne 1 ] || ! grep -qiF -- "$needle" "$tmp/err"; then
    echo "FAIL: $(basename "$program") $* -> rc=$rc, $lines stderr lines (want 1 containing '$needle'):"
    sed 's/^/    /' "$tmp/err"
    failures=$((failures + 1))
  else
    echo "ok: $(basename "$program") $* -> rc=$rc: $(cat "$tmp/err")"
  fi
}

fail_check() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

finish_checks() {
  [ $failures -eq 0 ] && echo "all $1 CLI checks passed"
  exit $failures
}
