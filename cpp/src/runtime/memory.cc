#include "rarbot/runtime/memory.h"

#include <map>
#include <stdexcept>

#include "rarbot/runtime/safety.h"

namespace rarbot::runtime {

std::vector<bool> FirstDemosPerObject(const std::vector<std::string>& object_ids, int per_object) {
  if (per_object < 0)
    throw std::invalid_argument("demos_per_object = " + std::to_string(per_object) +
                                " (expected >= 0; 0 keeps every demonstration)");
  std::map<std::string, int> seen;
  std::vector<bool> keep(object_ids.size());
  for (std::size_t i = 0; i < object_ids.size(); ++i)
    keep[i] = per_object == 0 || seen[object_ids[i]]++ < per_object;
  return keep;
}

void CheckCatalogSeed(const Memory& m, std::uint64_t catalog_seed) {
  for (const Demo& d : m.demos) {
    if (d.catalog_seed && *d.catalog_seed != catalog_seed)
      throw std::invalid_argument(
          "memory buffer " + m.source + ", demo " + d.name + " (" + d.object_id +
          "): collected on catalog seed " + std::to_string(*d.catalog_seed) +
          ", deployed with --catalog-seed " + std::to_string(catalog_seed) +
          " (expected the buffer's: under another seed the object of the same name is another "
          "object)");
  }
}

void ValidateMemory(const Memory& m) {
  const std::string where = "memory buffer " + m.source;
  if (m.demos.empty())
    throw std::invalid_argument(where + ": no demonstrations (expected at least one)");
  if (!m.index) throw std::invalid_argument(where + ": no feature index");
  for (std::size_t i = 0; i < m.demos.size(); ++i) {
    const Demo& d = m.demos[i];
    const std::string w = where + ", demo " + d.name;
    if (d.bottleneck.height != m.image_height || d.bottleneck.width != m.image_width)
      throw std::invalid_argument(w + ": bottleneck is " + std::to_string(d.bottleneck.height) +
                                  "x" + std::to_string(d.bottleneck.width) + " (expected " +
                                  std::to_string(m.image_height) + "x" +
                                  std::to_string(m.image_width) + ")");
    const auto& t = d.trajectory;
    if (t.twist.size() != t.gripper.size())
      throw std::invalid_argument(w + ": trajectory/twist has " + std::to_string(t.twist.size()) +
                                  " steps, trajectory/gripper " + std::to_string(t.gripper.size()) +
                                  " (expected equal)");
    if (!(t.dt > 0))
      throw std::invalid_argument(w + ": trajectory dt = " + std::to_string(t.dt) +
                                  " (expected > 0)");
    for (std::size_t s = 0; s < t.twist.size(); ++s) {
      if (!AllFinite(t.twist[s]))
        throw std::invalid_argument(w + ": trajectory/twist step " + std::to_string(s) +
                                    " is not finite");
      if (!(t.gripper[s] >= 0.0 && t.gripper[s] <= 1.0))
        throw std::invalid_argument(w + ": trajectory/gripper step " + std::to_string(s) + " = " +
                                    std::to_string(t.gripper[s]) + " (expected in [0, 1])");
    }
  }
}

}  // namespace rarbot::runtime
