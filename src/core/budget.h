// Memory budgets decided before the work: a tool estimates what an input will cost (voxels,
// film, fibers, pixels, output text) and refuses it up front, naming the key and the estimate,
// instead of running for minutes into std::bad_alloc.
#pragma once

#include <cstdint>
#include <string>

namespace knit {

/// The default budget, 16 GiB: sized for a 24 GiB machine, leaving a third to the system and
/// to the other processes of a farm node.
constexpr uint64_t kDefaultMemoryBudget = uint64_t(16) << 30;

/// The memory budget in bytes: the value given to setMemoryBudget (--max-memory), else the
/// environment variable KNIT_MAX_MEMORY, else kDefaultMemoryBudget. Throws knit::InputError
/// naming KNIT_MAX_MEMORY when it is set to something that is not a size.
uint64_t memoryBudget();
/// Where the budget came from, for messages: "--max-memory", "KNIT_MAX_MEMORY" or "default".
std::string memoryBudgetSource();
void setMemoryBudget(uint64_t bytes);

/// "16G", "512M", "1.5GiB", "300k", "1e9" (bytes; k/M/G/T and KiB/MiB/GiB/TiB are powers of
/// 1024) as bytes, in [1 MiB, 1 PiB]. Returns false for anything else.
bool parseByteSize(const std::string& text, uint64_t& bytes);
/// "1.5 GiB", "312 MiB", "12 KiB", "100 B".
std::string formatBytes(double bytes);

/// Throws knit::InputError(file, where, ...) when `estimateBytes` passes the budget: "WHAT needs
/// about 38.2 GiB, over the memory budget of 16 GiB (raise it with --max-memory or
/// KNIT_MAX_MEMORY)".
void checkMemory(const std::string& file, const std::string& where, double estimateBytes, const std::string& what);

}  // namespace knit
