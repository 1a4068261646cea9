// One point of a sweep run as a `dem run` process of its own (sweep_jobs.h):
// starting it with its output in the point's log, and reading that log
// afterwards for how it went.
#pragma once

#include <sched.h>
#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace dem {

// Where a job's `dem run` writes its output, every attempt appended.
std::filesystem::path jobLogPath(const std::filesystem::path& folder);

// A started process and where its run's lines begin in its log.
struct Started {
  pid_t pid;
  off_t log_start;
};

// Starts `words` (the program's path, then its arguments) from `program`
// with standard output and error appended to log_path (after a line naming
// the attempt), standard input from /dev/null, on `cpus` if given. The
// forwarded stop (stop_request.h) stays blocked in the child until its run
// has a handler for it; a sweep that dies asks it to stop. Throws
// std::runtime_error if the log cannot be written or no process started.
Started startProcess(const std::filesystem::path& program, const std::vector<std::string>& words,
                     const std::filesystem::path& log_path, const cpu_set_t* cpus);

// Whether a job ended as a stop request ends a run: checkpoint written, or
// stopped before its run had a handler for the signal.
bool stoppedOnRequest(int status);

// Why a job failed: its run's own message (the last "dem: error: " line of
// this attempt's part of the log), else how the process ended.
std::string failureMessage(const std::filesystem::path& log_path, off_t log_start, int status);

// The last line of a log that says something (progress, a note), or "";
// only its tail is read.
std::string lastLine(const std::filesystem::path& log_path);

}  // namespace dem
