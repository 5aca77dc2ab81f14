#include "common/env/physics_reset.h"

#include <mujoco/mjxmacro.h>

#include <cstring>
#include <string_view>

namespace es::env {
#if mjVERSION_HEADER == 222
namespace {

// Arrays whose rows are contacts or scalar constraints, or whose columns are constraints: MJDATA_POINTERS names
// them by these size symbols.
constexpr bool constraint_scratch(std::string_view rows, std::string_view cols) {
  return rows == "njmax" || rows == "nconmax" || cols.find("njmax") != std::string_view::npos;
}

}  // namespace

void reset_physics(const mjModel* m, mjData* d) {
  d->pstack = 0;
  d->maxuse_stack = d->maxuse_con = d->maxuse_efc = 0;
  std::memset(d->warning, 0, sizeof d->warning);
  std::memset(d->timer, 0, sizeof d->timer);
  std::memset(d->solver, 0, sizeof d->solver);
  d->solver_iter = d->solver_nnz = 0;
  d->solver_fwdinv[0] = d->solver_fwdinv[1] = 0;
  d->ne = d->nf = d->nefc = d->ncon = 0;
  d->time = 0;
  d->energy[0] = d->energy[1] = 0;

  MJDATA_POINTERS_PREAMBLE(m)
#define X(type, name, nr, nc)        \
  if (!constraint_scratch(#nr, #nc)) \
    std::memset(d->name, 0, sizeof(type) * static_cast<size_t>(m->nr) * static_cast<size_t>(nc));
  MJDATA_POINTERS
#undef X

  std::memcpy(d->qpos, m->qpos0, sizeof(mjtNum) * static_cast<size_t>(m->nq));
  for (int i = 0; i < m->nbody; ++i) {
    const int id = m->body_mocapid[i];
    if (id < 0) continue;
    std::memcpy(d->mocap_pos + 3 * id, m->body_pos + 3 * i, 3 * sizeof(mjtNum));
    std::memcpy(d->mocap_quat + 4 * id, m->body_quat + 4 * i, 4 * sizeof(mjtNum));
  }
}
#else
// The header fields and the buffer layout above are MuJoCo 2.2's; another version resets as it knows how.
void reset_physics(const mjModel* m, mjData* d) { mj_resetData(m, d); }
#endif

}  // namespace es::env
