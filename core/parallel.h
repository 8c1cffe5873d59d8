// matgraph — core/parallel.h: the task arenas the evaluator and the path tracer run in.
#pragma once

#include <tbb/task_arena.h>

namespace matgraph {

/// A process-wide task arena of `threads` threads (at least 1), made on first use and kept: every graph
/// evaluation, node run and render that asks for the same count shares it. Why not a fresh
/// `tbb::task_arena` per call: oneTBB 2021.8 (Debian 12) keeps about 7 KB of every arena made and
/// destroyed, so a studio session or a Python loop that evaluates ten thousand times grew by 60-70 MB
/// (tests/nodes/test_soak.cpp). Several threads may execute in one arena at once; run the work inside
/// `tbb::this_task_arena::isolate` when a caller may already be inside the arena (a node that evaluates
/// a graph) so that its wait does not pick up the outer caller's tasks.
tbb::task_arena& shared_task_arena(int threads);

}  // namespace matgraph
