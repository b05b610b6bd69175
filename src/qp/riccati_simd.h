// The vector type and the force-inline marker of the structured QP solver's kernels
// (riccati_stage_kernels.h, riccati_row_kernels.h).
//
// Every kernel is force-inlined into entry points that exist twice: for the baseline x86-64
// target (SSE2) and for AVX2 + FMA, picked at run time (`CpuHasAvx2Fma`). The kernel headers
// define everything in an unnamed namespace and are included by riccati_qp_solver.cc only: all
// of it is one translation unit, compiled with the flags CMakeLists.txt gives that file
// (reassociation and contraction, which the vectorised loops and the FMAs need), and nothing
// with external linkage is compiled for AVX2, so no AVX2 code can leak into callers on a CPU
// without it. Including them into a second translation unit would compile a second copy, with
// whatever flags that unit has.
#pragma once

#define SWARMPC_KERNEL inline __attribute__((always_inline))

namespace swarmpc::riccati {

// Four doubles as one vector (GCC vector extension): one AVX2 register, or two SSE2 ones on
// the baseline target. Loads and stores go through memcpy (unaligned, no aliasing questions;
// they compile to single vector moves).
typedef double Double4 __attribute__((vector_size(32)));

}  // namespace swarmpc::riccati
