// The pair pass's law loops on their own, for llvm-mca (mca_law_loops.sh):
// chunkForces as pairBlock calls it for a law of constant stiffness (the
// race's), one chunk of kPairChunk pairs.
#include "pair_forces.h"
using namespace dem;
using Law = LinearSpringCoulomb<false>;
void lawLoops(const Law law, double dt, detail::PairInputs& in, std::size_t lanes, double* h0, double* h1, double* h2,
              PairResult* out) {
#ifdef LAW_IN_STAGES  // law_in_stages.diff applied
  if (law.hasConstantStiffness()) detail::chunkForces<Law, true>(law, dt, in, lanes, h0, h1, h2, out);
#else
  if (law.hasConstantStiffness()) detail::chunkForces(law, dt, in, lanes, h0, h1, h2, out);
#endif
}
