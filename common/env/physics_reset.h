#pragma once
// Restarting a simulation without mj_resetData's cost. mj_resetData zeroes the whole mjData buffer, most of it the
// contact and constraint scratch sized by nconmax and njmax (3.2 MB at MuJoCo's default njmax of 500, 0.1 ms a
// reset: a twentieth of an untrained Hopper's episode). MuJoCo writes that scratch before it reads it (entries
// 0..ncon−1 and 0..nefc−1 of each step), so zeroing it changes nothing.

#include <mujoco/mujoco.h>

namespace es::env {

// Leaves d as mj_resetData(m, d) would, except the arrays sized by nconmax or njmax, which keep stale values no
// step reads: the header (stack, counters, warnings, time) cleared, every other array zeroed, qpos = qpos0 and
// the mocap bodies at their model poses. Allocates nothing. Built against a MuJoCo other than 2.2, whose mjData
// differs, it is mj_resetData.
void reset_physics(const mjModel* m, mjData* d);

}  // namespace es::env
