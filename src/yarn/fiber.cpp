#include "yarn/fiber.h"

namespace knit {

double Fiber::length() const {
  double len = 0;
  for (size_t i = 1; i < points.size(); ++i) len += (points[i] - points[i - 1]).cast<double>().norm();
  return len;
}

double totalVolume(const FiberSet& fibers) {
  double v = 0;
  for (const auto& f : fibers) v += f.volume();
  return v;
}

}  // namespace knit
