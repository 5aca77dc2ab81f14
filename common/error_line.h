#pragma once
// How every es-rl program refuses bad input: one line on stderr, "<program>: error: <what>".

#include <string>

namespace es {

// Prints what as that one line: newlines folded (MuJoCo's parser messages span several), and CLI11's wording for
// a flag given more than once ("--steps: At Most 1 required but received 2") said plainly.
void print_error(const std::string& program, const std::string& what);

}  // namespace es
