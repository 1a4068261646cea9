// `dem sweep --jobs N`: up to N points of a sweep at once, each run by a
// `dem run` process of its own (the command --list prints for it), its
// progress in <point folder>/sweep_log.txt (every attempt, each under a line
// of its own). Processes rather than threads: the
// HDF5 library the solver links is not thread-safe, and a point that crashes
// takes no other with it.
//
// Points that share a prepared specimen (specimen_store.h) wait until the
// first of them has stored it, then start their shear from it: the specimen
// is prepared once, as it is when the points run one at a time. A stop request
// (Ctrl-C, SIGTERM) is passed on to every running point with
// kForwardedStopSignal; each writes its checkpoint and ends, and the sweep
// then throws RunStopped (running it again resumes them). A point whose sweep
// process dies is asked to stop the same way.
//
// The sweep's own log names each point's start and end and, every
// status_interval_s, each running point's latest progress line.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <vector>

#include "sweep_file.h"
#include "sweep_run.h"

namespace dem {

// Runs sweep.points[i] for every i in `points` (in that order as jobs free
// up), options.jobs at a time on options.threads threads each (0: the cores
// shared out among the jobs), through options.dem_binary; records[i] gets
// what each point's folder holds at its end. Lines for the points' starts
// and ends go to `log`. A point that cannot start fails alone.
void runPointsAsJobs(const Sweep& sweep, const std::vector<std::size_t>& points, const SweepOptions& options,
                     std::ostream& log, std::vector<PointRecord>& records);

}  // namespace dem
