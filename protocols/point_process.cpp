#include "point_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "stop_request.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

std::string errnoText(int error) { return std::strerror(error); }

// A descriptor at 3 or above (so that the child's dup2 onto 0, 1 and 2
// cannot clobber it), close-on-exec.
int highDescriptor(int fd) {
  if (fd < 0 || fd >= 3) return fd;
  const int high = ::fcntl(fd, F_DUPFD_CLOEXEC, 3);
  ::close(fd);
  return high;
}

std::string joined(const std::vector<std::string>& words) {
  std::string line;
  for (const std::string& w : words) line += (line.empty() ? "" : " ") + w;
  return line;
}

}  // namespace

fs::path jobLogPath(const fs::path& folder) { return folder / "sweep_log.txt"; }

// Starts `words` (the program's path, then its arguments) from `program`
// with standard output and error appended to log_path (after a line naming
// the attempt), standard input from /dev/null, on `cpus` if given. Between
// fork and exec only async-signal-safe calls.
Started startProcess(const fs::path& program, const std::vector<std::string>& words, const fs::path& log_path,
                     const cpu_set_t* cpus) {
  std::vector<std::string> args = words;
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int log_fd = highDescriptor(::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644));
  if (log_fd < 0) throw std::runtime_error("cannot write " + log_path.string() + ": " + errnoText(errno));
  const int null_fd = highDescriptor(::open("/dev/null", O_RDONLY | O_CLOEXEC));
  if (null_fd < 0) {
    const int error = errno;
    ::close(log_fd);
    throw std::runtime_error("cannot open /dev/null: " + errnoText(error));
  }
  // Each attempt's lines start under a line of their own: the log keeps every attempt.
  const std::time_t now = std::time(nullptr);
  char when[32];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S", std::localtime(&now));
  const std::string head = "---- dem sweep, " + std::string(when) + ": " + joined(words) + "\n";
  const bool head_written = ::write(log_fd, head.data(), head.size()) == static_cast<ssize_t>(head.size());
  const off_t log_start = ::lseek(log_fd, 0, SEEK_END);
  if (!head_written || log_start < 0) {
    const int error = errno;
    ::close(log_fd);
    ::close(null_fd);
    throw std::runtime_error("cannot write " + log_path.string() + ": " + errnoText(error));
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
    if (cpus) ::sched_setaffinity(0, sizeof(cpu_set_t), cpus);
    ::dup2(null_fd, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    ::close_range(3, ~0U, 0);  // nothing of the sweep's (or its launcher's) reaches the run
    ::execv(program.c_str(), argv.data());
    constexpr char kMessage[] = "dem sweep: cannot start the point's `dem run` (execv failed)\n";
    [[maybe_unused]] const ssize_t written = ::write(2, kMessage, sizeof kMessage - 1);
    ::_exit(127);
  }
  const int fork_error = errno;
  pthread_sigmask(SIG_SETMASK, &before, nullptr);
  ::close(log_fd);
  ::close(null_fd);
  if (pid < 0) throw std::runtime_error("cannot start the point's `dem run` (fork): " + errnoText(fork_error));
  return {pid, log_start};
}

// The last line of a log that says something (progress, a note), or "" ;
// only its tail is read.
std::string lastLine(const fs::path& log_path) {
  std::ifstream in(log_path, std::ios::binary | std::ios::ate);
  if (!in) return {};
  const std::streamoff size = in.tellg();
  constexpr std::streamoff kTail = 4096;
  in.seekg(std::max<std::streamoff>(0, size - kTail));
  std::string line, last;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    // An interactive progress line rewrites itself with carriage returns: its newest state.
    if (const std::size_t cr = line.rfind('\r'); cr != std::string::npos) line.erase(0, cr + 1);
    if (!line.empty() && line.rfind("----", 0) != 0) last = line;
  }
  return last;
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
// this attempt's part of the log), else how the process ended.
std::string failureMessage(const fs::path& log_path, off_t log_start, int status) {
  std::ifstream in(log_path, std::ios::binary);
  in.seekg(log_start);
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

}  // namespace dem
