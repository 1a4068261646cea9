// One run per output folder at a time. Two runs writing the same folder (the
// same command started twice by mistake, two sweeps over one study, a batch
// job requeued while the first still runs) would interleave checkpoints and
// results; the second refuses at once instead. The lock is the kernel's
// (flock on <folder>/.lock, an empty file left in place): it ends with the
// process however that ends, kill -9 included.
#pragma once

#include <filesystem>

namespace dem {

class FolderLock {
 public:
  // Takes the folder's lock or throws RunError naming the folder. Where the
  // file system has no locks (some network file systems), runs unguarded.
  explicit FolderLock(const std::filesystem::path& folder);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace dem
