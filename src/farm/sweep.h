// knitfarm sweep: one scene per combination of varied values, and the manifest that renders
// them (knitrender SCENE -o renders/ID.exr, with the PNG beside it).
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "farm/manifest.h"

namespace knit::farm {

/// One --vary KEY=V1,V2,...: a JSON pointer into the scene and its values. Each value is read
/// as JSON ([0.8, 0.2, 0.2], 16, true, "seed") and otherwise taken as a string (stockinette);
/// commas inside brackets, braces or quotes do not split values.
struct Vary {
  std::string pointer;
  std::vector<nlohmann::json> values;
};

/// Parses "KEY=V1,V2,..."; throws knit::InputError naming the option when it is malformed.
Vary parseVary(const std::string& arg);

/// "[0.8,0.2,0.2]" or "stockinette": a value as a label or file-name part shows it.
std::string valueLabel(const nlohmann::json& v);

struct SweepSpec {
  std::filesystem::path base;        ///< the base scene
  std::vector<Vary> vary;            ///< combined as a Cartesian product, the last one fastest
  std::filesystem::path farmDir;     ///< must not exist yet (or be empty)
  std::filesystem::path knitrender;  ///< argv[0] of the jobs ("knitrender": beside knitfarm)
};

/// Writes FARMDIR/scenes/ID.json for every combination, FARMDIR/jobs.jsonl and
/// FARMDIR/farm.json. Every scene is validated by the scene reader first: an unknown key, a
/// value the scene rejects or a pointer into nothing is one knit::InputError naming the
/// --vary option, and nothing is written. Returns the jobs.
std::vector<Job> writeSweep(const SweepSpec& spec);

}  // namespace knit::farm
