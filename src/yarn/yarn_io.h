// Yarn parameter files (JSON, keys documented in docs/yarn-format.md) and fiber files: OBJ
// polylines and Cem Yuksel's binary BCC hair format.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "yarn/fiber.h"
#include "yarn/yarn_params.h"

namespace knit {

class JsonObject;

/// Reads yarn parameters from a JSON object (every key optional, unknown keys are errors).
/// Impossible values throw knit::InputError naming the key's JSON pointer; values outside
/// Table 5.B.1 are appended to `warnings` as "file: pointer: message".
YarnParams readYarnParams(JsonObject& obj, std::vector<std::string>* warnings);

/// Reads a yarn parameter file.
YarnParams loadYarnFile(const std::filesystem::path& file, std::vector<std::string>* warnings);

/// The key tables of docs/yarn-format.md, generated from the tables readYarnParams reads by
/// (src/core/param_table.h): ("yarn", the raw yarn's), ("cord", the fourth level's),
/// ("flyaways", Alg. 2's), each as Markdown.
std::vector<std::pair<std::string, std::string>> yarnFormatTables();

/// The parameters as a JSON document with every key (round-trips through readYarnParams).
std::string yarnParamsJson(const YarnParams& p);

/// Writes a yarn parameter file atomically.
void saveYarnFile(const std::filesystem::path& file, const YarnParams& p);

/// Writes fibers as OBJ polylines ("v" vertices, one "l" element per fiber), atomically.
void writeFibersObj(const std::filesystem::path& file, const FiberSet& fibers);

/// Writes fibers in the BCC format (Cem Yuksel, cemyuksel.com/cyCodeBase): a 64-byte header
/// { "BCC", 0x44 (4-byte integers and floats), "C0" (uniform Catmull-Rom curves through the
/// vertices), 3 dimensions, up axis 2 (z), uint64 curve count, uint64 point count, 40 bytes
/// of info }, then per curve an int32 point count and the points as float triples. Atomic.
void writeFibersBcc(const std::filesystem::path& file, const FiberSet& fibers);

/// Reads a BCC file written by writeFibersBcc (or any 3D "C0"/"PL" BCC file). Fiber radii are
/// not stored in BCC; they are set to `radius`.
FiberSet readFibersBcc(const std::filesystem::path& file, float radius = 0.01f);

}  // namespace knit
