// SCRATCH: the variant switches of the far-pair experiments, set at run time.
#pragma once
#include <cstddef>
namespace dem::scratch {
struct Variant {
  std::size_t drop_far = static_cast<std::size_t>(-1), drop_some = 0, far = 0, fake = 0;
  bool ftz = false, nocopy = false, skip_a = false, far_prefetch = false;
};
inline Variant g;
}  // namespace dem::scratch
