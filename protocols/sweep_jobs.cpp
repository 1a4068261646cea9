#include "sweep_jobs.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

#include "case_run.h"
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
  std::string preparation;  // its preparation key (specimen_store.h)
  std::chrono::steady_clock::time_point start;
};

fs::path jobLogPath(const fs::path& folder) { return folder / "sweep_log.txt"; }

std::string errnoText(int error) { return std::strerror(error); }

// Starts `words` (an absolute program path, then its arguments) with standard
// output and error appended to log_path and standard input from /dev/null.
// Between fork and exec only async-signal-safe calls.
pid_t startProcess(const std::vector<std::string>& words, const fs::path& log_path) {
  std::vector<std::string> args = words;
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw std::runtime_error("cannot write " + log_path.string() + ": " + errnoText(errno));
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (null_fd < 0) {
    const int error = errno;
    ::close(log_fd);
    throw std::runtime_error("cannot open /dev/null: " + errnoText(error));
  }
  // The forwarded stop stays blocked in the child until its run has a handler
  // for it (installStopHandlers unblocks it); its default action would end it.
  sigset_t forwarded, before;
  sigemptyset(&forwarded);
  sigaddset(&forwarded, kForwardedStopSignal);
  pthread_sigmask(SIG_BLOCK, &forwarded, &before);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // A sweep that dies (kill -9) asks its jobs to stop rather than leave them running unseen.
    ::prctl(PR_SET_PDEATHSIG, kForwardedStopSignal);
    if (::getppid() != parent) ::kill(::getpid(), kForwardedStopSignal);
    ::dup2(null_fd, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    ::execv(argv[0], argv.data());
    constexpr char kMessage[] = "dem sweep: cannot start the point's `dem run` (execv failed)\n";
    [[maybe_unused]] const ssize_t written = ::write(2, kMessage, sizeof kMessage - 1);
    ::_exit(127);
  }
  const int fork_error = errno;
  pthread_sigmask(SIG_SETMASK, &before, nullptr);
  ::close(log_fd);
  ::close(null_fd);
  if (pid < 0) throw std::runtime_error("cannot start a job for the sweep (fork): " + errnoText(fork_error));
  return pid;
}

// Whether a job ended as a stop request ends a run: checkpoint written, or
// stopped before its run had a handler for the signal.
bool stoppedOnRequest(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status) == 130;
  if (!WIFSIGNALED(status)) return false;
  const int s = WTERMSIG(status);
  return s == kForwardedStopSignal || s == SIGINT || s == SIGTERM;
}

// Why a job failed: its run's own message (the last "dem: error: " line of
// its log), else how the process ended.
std::string failureMessage(const fs::path& log_path, int status) {
  std::ifstream in(log_path, std::ios::binary);
  std::string line, message;
  constexpr std::string_view kPrefix = "dem: error: ";
  while (std::getline(in, line))
    if (line.rfind(kPrefix, 0) == 0) message = line.substr(kPrefix.size());
  if (!message.empty()) return message;
  std::ostringstream s;
  s << "its `dem run` ";
  if (WIFSIGNALED(status))
    s << "was ended by signal " << WTERMSIG(status) << " (" << strsignal(WTERMSIG(status)) << ")";
  else
    s << "ended with exit status " << WEXITSTATUS(status);
  s << "; see " << log_path.string();
  return s.str();
}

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
        start(*next);
        waiting.erase(next);
      }
      if (!reapEnded()) std::this_thread::sleep_for(kPollInterval);
    }
    log_.flush();
    if (stopping) {
      log_ << "sweep " << sweep_.name << ": stopped on request; run the same command again to continue\n";
      log_.flush();
      throw RunStopped("sweep " + sweep_.name + " stopped on request; its running points wrote their checkpoints");
    }
  }

  ~JobRunner() {
    // Only on an exception of our own (a job that could not start, a full
    // disk): the jobs still running are asked to stop and waited for, so
    // that none outlives the sweep unseen.
    for (const Job& j : running_) ::kill(j.pid, kForwardedStopSignal);
    for (const Job& j : running_) {
      int status = 0;
      while (::waitpid(j.pid, &status, 0) < 0 && errno == EINTR) {
      }
    }
  }

 private:
  const SweepPoint& point(std::size_t i) const { return sweep_.points.at(i); }
  fs::path folder(std::size_t i) const { return pointFolder(out_, point(i)); }

  // A point may start unless another running point prepares the specimen it
  // would take (one preparation per specimen, as one at a time); a point with
  // a checkpoint of its own resumes from it and takes nothing from the store.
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

  void start(std::size_t i) {
    const fs::path dir = folder(i);
    std::error_code ec;
    const bool resuming = fs::exists(checkpointPath(dir), ec);
    fs::create_directories(dir);
    fs::remove(sweepErrorPath(dir), ec);
    Job j;
    j.point = i;
    j.preparation = preparationKey(point(i).resolved);
    j.start = std::chrono::steady_clock::now();
    j.pid = startProcess(pointRunCommand(o_.dem_binary, out_, point(i), o_.threads), jobLogPath(dir));
    running_.push_back(j);
    log_ << pointLabel(sweep_, point(i)) << (resuming ? ": resuming from its checkpoint" : ": running")
         << " (its progress in " << jobLogPath(dir).string() << ")\n";
    log_.flush();
  }

  // Records every job that has ended; whether any had.
  bool reapEnded() {
    bool any = false;
    for (auto it = running_.begin(); it != running_.end();) {
      int status = 0;
      const pid_t r = ::waitpid(it->pid, &status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++it;
        continue;
      }
      if (r < 0) {
        const int error = errno;
        PointRecord lost;
        lost.status = PointStatus::Failed;
        lost.message = "its `dem run` (process " + std::to_string(it->pid) + ") was lost: " + errnoText(error);
        record(*it, std::move(lost));
      } else {
        finish(*it, status);
      }
      it = running_.erase(it);
      any = true;
    }
    return any;
  }

  void finish(const Job& j, int status) {
    const fs::path dir = folder(j.point);
    const std::string name = pointLabel(sweep_, point(j.point));
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      records_[j.point] = inspectPoint(point(j.point), dir);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - j.start).count();
      log_ << name << ": finished in " << std::lround(s) << " s\n";
    } else if (stoppedOnRequest(status)) {
      records_[j.point] = inspectPoint(point(j.point), dir);
      log_ << name << ": stopped; it resumes from its checkpoint when the sweep runs again\n";
    } else {
      PointRecord r;
      r.status = PointStatus::Failed;
      r.message = failureMessage(jobLogPath(dir), status);
      record(j, std::move(r));
      return;
    }
    log_.flush();
  }

  // A failed point: its message kept in the folder, as in a sweep run one point at a time.
  void record(const Job& j, PointRecord failed) {
    const fs::path dir = folder(j.point);
    std::ofstream(sweepErrorPath(dir), std::ios::trunc) << failed.message << '\n';
    log_ << pointLabel(sweep_, point(j.point)) << ": failed: " << failed.message << '\n';
    log_.flush();
    records_[j.point] = std::move(failed);
  }

  const Sweep& sweep_;
  const SweepOptions& o_;
  std::ostream& log_;
  std::vector<PointRecord>& records_;
  const fs::path out_, store_;
  std::vector<Job> running_;
  std::set<std::size_t> told_waiting_;
};

}  // namespace

void runPointsAsJobs(const Sweep& sweep, const std::vector<std::size_t>& points, const SweepOptions& options,
                     std::ostream& log, std::vector<PointRecord>& records) {
  JobRunner runner(sweep, options, log, records);
  runner.run(points);
}

}  // namespace dem
