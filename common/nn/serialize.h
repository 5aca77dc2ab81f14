#pragma once
// Binary MLP checkpoints: magic, format version, spec, parameter count, little-endian float32 parameters, and a
// CRC-32 of all the preceding bytes.

#include <istream>
#include <ostream>

#include "common/nn/mlp.h"

namespace es::nn {

// Throws std::runtime_error if the stream fails.
void write_mlp(std::ostream& os, const Mlp& mlp);

// Loads parameters into an existing MLP whose spec must equal the stored one. Throws std::runtime_error (message
// starting "checkpoint:", e.g. "checkpoint: expected MLP 11-256-256-3, found 17-256-256-6") on a wrong magic,
// version, spec or count, a checksum failure or a truncated stream; mlp is left unchanged then.
void read_mlp_params(std::istream& is, Mlp& mlp);

// Builds an MLP from the stored spec and parameters, with the same checks.
Mlp read_mlp(std::istream& is);

}  // namespace es::nn
