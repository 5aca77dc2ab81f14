#pragma once
// Subnormal floats as zero, within a scope of the calling thread.

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace es::nn {

// Sets the thread's flush-to-zero and denormals-are-zero modes (x86 MXCSR) and restores the previous modes on
// exit. Intel cores take a slow microcode assist on each arithmetic operation with a subnormal operand or
// result. Within the scope a value below FLT_MIN (1.2e-38) reads and writes as 0. Off x86 it does nothing.
class ScopedFlushDenormals {
 public:
#if defined(__SSE__)
  ScopedFlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | kFlushToZero | kDenormalsAreZero); }
  ~ScopedFlushDenormals() { _mm_setcsr(saved_); }
#else
  ScopedFlushDenormals() = default;
#endif
  ScopedFlushDenormals(const ScopedFlushDenormals&) = delete;
  ScopedFlushDenormals& operator=(const ScopedFlushDenormals&) = delete;

 private:
#if defined(__SSE__)
  static constexpr unsigned kFlushToZero = 0x8000;      // MXCSR bit 15
  static constexpr unsigned kDenormalsAreZero = 0x0040;  // MXCSR bit 6
  unsigned saved_;
#endif
};

}  // namespace es::nn
