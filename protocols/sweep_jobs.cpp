#include "sweep_jobs.h"

#include <omp.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <ostream>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>

#include "case_run.h"
#include "point_process.h"
#include "specimen_store.h"
#include "stop_request.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

// How often the sweep looks for ended jobs, a stored specimen and a stop request.
constexpr auto kPollInterval = std::chrono::milliseconds(50);

struct Job {
  pid_t pid = -1;
  std::size_t point = 0;
  std::size_t slot = 0;  // which of the jobs' places it runs on (cpu_sets)
  // Its preparation key (specimen_store.h), or empty when it resumed from a
  // checkpoint of its own: such a run may be past its consolidation and
  // store no specimen (the store emptied meanwhile); better that a point
  // sharing its key prepare one alongside (the same bits) than wait for the
  // whole run.
  std::string preparation;
  off_t log_start = 0;  // where this run's lines begin in its log
  std::chrono::steady_clock::time_point start;
};

// The cores of each job slot when OpenMP binds threads (OMP_PROC_BIND,
// OMP_PLACES): libgomp then pins this process's main thread to its first
// place, and a job forked from it would inherit that one-core mask, all jobs
// on one core. Slot k gets places k*threads ... k*threads+threads-1 (modulo
// the places). Empty when OpenMP does not bind: the kernel spreads the jobs.
std::vector<cpu_set_t> slotCpuSets(int jobs, int threads) {
  if (omp_get_proc_bind() == omp_proc_bind_false) return {};
  const int places = omp_get_num_places();
  if (places <= 0) return {};
  std::vector<cpu_set_t> sets(static_cast<std::size_t>(jobs));
  for (int k = 0; k < jobs; ++k) {
    CPU_ZERO(&sets[k]);
    for (int t = 0; t < threads; ++t) {
      const int place = (k * threads + t) % places;
      std::vector<int> ids(static_cast<std::size_t>(omp_get_place_num_procs(place)));
      omp_get_place_proc_ids(place, ids.data());
      for (const int id : ids) CPU_SET(id, &sets[k]);
    }
  }
  return sets;
}

// SIGCHLD at its default while the jobs run: ignored, the kernel would reap
// them itself and waitpid could not tell how they ended.
class DefaultChildSignal {
 public:
  DefaultChildSignal() {
    struct sigaction plain {};
    plain.sa_handler = SIG_DFL;
    sigemptyset(&plain.sa_mask);
    ::sigaction(SIGCHLD, &plain, &before_);
  }
  ~DefaultChildSignal() { ::sigaction(SIGCHLD, &before_, nullptr); }
  DefaultChildSignal(const DefaultChildSignal&) = delete;
  DefaultChildSignal& operator=(const DefaultChildSignal&) = delete;

 private:
  struct sigaction before_ {};
};

class JobRunner {
 public:
  JobRunner(const Sweep& sweep, const SweepOptions& o, std::ostream& log, std::vector<PointRecord>& records)
      : sweep_(sweep),
        o_(o),
        log_(log),
        records_(records),
        out_(fs::absolute(o.out_dir).lexically_normal()),
        store_(sweepSpecimenStore(out_)) {}

  void run(const std::vector<std::size_t>& points) {
    const DefaultChildSignal child_signal;
    const int cores = omp_get_num_procs();
    const int at_once = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(o_.jobs), points.size()));
    // Unless told, the jobs share the cores out (all of them when fewer points are left than jobs).
    threads_ = o_.threads > 0 ? o_.threads : std::max(1, cores / std::max(1, at_once));
    slot_cpus_ = slotCpuSets(o_.jobs, threads_);
    slot_busy_.assign(static_cast<std::size_t>(o_.jobs), false);
    running_.reserve(static_cast<std::size_t>(o_.jobs));
    to_run_ = points.size();
    log_ << "sweep " << sweep_.name << ": " << points.size() << (points.size() == 1 ? " point" : " points")
         << " to run, " << o_.jobs << " at a time on " << threads_ << " thread" << (threads_ > 1 ? "s" : "")
         << " each\n";
    if (at_once * threads_ > cores)
      log_ << "sweep " << sweep_.name << ": note: " << at_once << " jobs of " << threads_ << " thread"
           << (threads_ > 1 ? "s" : "") << " on " << cores << " cores share them (fewer jobs or --threads would not)\n";
    log_.flush();

    std::deque<std::size_t> waiting(points.begin(), points.end());
    bool stopping = false;
    while (!waiting.empty() || !running_.empty()) {
      if (stopRequested() && !stopping) {
        stopping = true;
        if (!running_.empty())
          log_ << "sweep " << sweep_.name << ": stop requested; the " << running_.size()
               << " running points write their checkpoints and stop\n";
        for (const Job& j : running_) ::kill(j.pid, kForwardedStopSignal);
      }
      if (stopping && running_.empty()) break;
      while (!stopping && running_.size() < static_cast<std::size_t>(o_.jobs)) {
        const auto next = std::find_if(waiting.begin(), waiting.end(), [&](std::size_t i) { return mayStart(i); });
        if (next == waiting.end()) break;
        const std::size_t i = *next;
        waiting.erase(next);
        start(i);
      }
      if (!reapEnded()) std::this_thread::sleep_for(kPollInterval);
      tellStatus();
    }
    log_.flush();
    if (stopping) {
      log_ << "sweep " << sweep_.name << ": stopped on request; run the same command again to continue\n";
      log_.flush();
      throw RunStopped("sweep " + sweep_.name + " stopped on request; its running points wrote their checkpoints");
    }
  }

  ~JobRunner() {
    // Only on an unexpected exception (out of memory): the jobs still running
    // are asked to stop and waited for, so that none outlives the sweep unseen.
    if (running_.empty()) return;
    log_ << "sweep " << sweep_.name << ": waiting for the " << running_.size()
         << " running points to write their checkpoints and stop\n";
    log_.flush();
    for (const Job& j : running_) ::kill(j.pid, kForwardedStopSignal);
    for (const Job& j : running_) {
      int status = 0;
      while (::waitpid(j.pid, &status, 0) < 0 && errno == EINTR) {
      }
    }
  }

  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

 private:
  const SweepPoint& point(std::size_t i) const { return sweep_.points.at(i); }
  fs::path folder(std::size_t i) const { return pointFolder(out_, point(i)); }

  // A point may start unless another running point prepares the specimen it
  // would take (one preparation per specimen, as one at a time); a point with
  // a checkpoint of its own resumes from it and takes nothing from the store.
  // Only a job that started afresh counts as preparing (Job::preparation).
  bool mayStart(std::size_t i) {
    std::error_code ec;
    if (fs::exists(checkpointPath(folder(i)), ec)) return true;
    const std::string key = preparationKey(point(i).resolved);
    const auto preparer =
        std::find_if(running_.begin(), running_.end(), [&](const Job& j) { return j.preparation == key; });
    if (preparer == running_.end() || holdsSpecimen(store_, point(i).resolved)) return true;
    if (told_waiting_.insert(i).second) {
      log_ << pointLabel(sweep_, point(i)) << ": waits for the specimen " << pointLabel(sweep_, point(preparer->point))
           << " prepares\n";
      log_.flush();
    }
    return false;
  }

  // A point that cannot start (its folder cannot be made, no process to be
  // had) fails alone, as a point of a sweep run one at a time does.
  void start(std::size_t i) {
    const fs::path dir = folder(i);
    try {
      std::error_code ec;
      const bool resuming = fs::exists(checkpointPath(dir), ec);
      fs::create_directories(dir);
      fs::remove(sweepErrorPath(dir), ec);
      Job j;
      j.point = i;
      j.slot = static_cast<std::size_t>(std::find(slot_busy_.begin(), slot_busy_.end(), false) - slot_busy_.begin());
      if (!resuming) j.preparation = preparationKey(point(i).resolved);
      j.start = std::chrono::steady_clock::now();
      const std::vector<std::string> words = pointRunCommand(o_.dem_binary, out_, point(i), threads_);
      const fs::path program = o_.exec_self ? fs::path("/proc/self/exe") : o_.dem_binary;
      const Started started =
          startProcess(program, words, jobLogPath(dir), slot_cpus_.empty() ? nullptr : &slot_cpus_.at(j.slot));
      j.pid = started.pid;
      j.log_start = started.log_start;
      running_.push_back(j);
      slot_busy_.at(j.slot) = true;
      log_ << pointLabel(sweep_, point(i)) << (resuming ? ": resuming from its checkpoint" : ": running")
           << " (its progress in " << jobLogPath(dir).string() << ")\n";
      log_.flush();
    } catch (const std::exception& e) {
      PointRecord r;
      r.status = PointStatus::Failed;
      r.message = std::string("could not start: ") + e.what();
      record(i, std::move(r));
    }
  }

  // Every status interval, each running point's latest progress line (when
  // it changed): where an overnight study stands, from the sweep's own log.
  void tellStatus() {
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_status_).count() < o_.status_interval_s) return;
    last_status_ = now;
    for (const Job& j : running_) {
      const std::string line = lastLine(jobLogPath(folder(j.point)));
      std::string& told = last_told_[j.point];
      if (line.empty() || line == told) continue;
      told = line;
      log_ << pointLabel(sweep_, point(j.point)) << ": " << line << '\n';
    }
    log_.flush();
  }

  // Records every job that has ended; whether any had.
  bool reapEnded() {
    bool any = false;
    for (std::size_t k = 0; k < running_.size();) {
      int status = 0;
      const pid_t r = ::waitpid(running_[k].pid, &status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++k;
        continue;
      }
      const int error = errno;
      const Job j = running_[k];
      running_.erase(running_.begin() + static_cast<std::ptrdiff_t>(k));
      slot_busy_.at(j.slot) = false;
      any = true;
      if (r < 0) {
        PointRecord lost;
        lost.status = PointStatus::Failed;
        lost.message = "its `dem run` (process " + std::to_string(j.pid) + ") was lost: " + std::strerror(error);
        record(j.point, std::move(lost));
      } else {
        finish(j, status);
      }
    }
    return any;
  }

  void finish(const Job& j, int status) {
    const fs::path dir = folder(j.point);
    const std::string name = pointLabel(sweep_, point(j.point));
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      records_[j.point] = inspectPoint(point(j.point), dir);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - j.start).count();
      log_ << name << ": finished in " << std::lround(s) << " s" << countEnded() << '\n';
    } else if (stoppedOnRequest(status)) {
      records_[j.point] = inspectPoint(point(j.point), dir);
      log_ << name << ": stopped; it resumes from its checkpoint when the sweep runs again\n";
    } else {
      PointRecord r;
      r.status = PointStatus::Failed;
      r.message = failureMessage(jobLogPath(dir), j.log_start, status);
      record(j.point, std::move(r));
      return;
    }
    log_.flush();
  }

  // A failed point: its message kept in the folder, as in a sweep run one point at a time.
  void record(std::size_t i, PointRecord failed) {
    std::error_code ec;
    if (fs::is_directory(folder(i), ec))
      std::ofstream(sweepErrorPath(folder(i)), std::ios::trunc) << failed.message << '\n';
    log_ << pointLabel(sweep_, point(i)) << ": failed: " << failed.message << countEnded() << '\n';
    log_.flush();
    records_[i] = std::move(failed);
  }

  // Counts one more point ended; " (3 of 8 done)": how far the points this sweep runs have come.
  std::string countEnded() {
    ++ended_;
    return " (" + std::to_string(ended_) + " of " + std::to_string(to_run_) + " done)";
  }

  const Sweep& sweep_;
  const SweepOptions& o_;
  std::ostream& log_;
  std::vector<PointRecord>& records_;
  const fs::path out_, store_;
  int threads_ = 1;
  std::vector<cpu_set_t> slot_cpus_;
  std::vector<bool> slot_busy_;
  std::vector<Job> running_;
  std::set<std::size_t> told_waiting_;
  std::chrono::steady_clock::time_point last_status_ = std::chrono::steady_clock::now();
  std::map<std::size_t, std::string> last_told_;  // the progress line each point's status last gave
  std::size_t to_run_ = 0, ended_ = 0;
};

}  // namespace

void runPointsAsJobs(const Sweep& sweep, const std::vector<std::size_t>& points, const SweepOptions& options,
                     std::ostream& log, std::vector<PointRecord>& records) {
  JobRunner runner(sweep, options, log, records);
  runner.run(points);
}

}  // namespace dem
