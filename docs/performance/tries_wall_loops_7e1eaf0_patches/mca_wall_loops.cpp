#include "wall_forces.h"
using namespace dem;
using Law = LinearSpringCoulomb<false>;
void wallLaw(const Law& law, double dt, WallContactList& wc, detail::WallEntryBatch& batch) {
  detail::wallEntryForces(law, dt, wc, batch);
}
