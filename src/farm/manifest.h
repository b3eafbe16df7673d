// A farm directory and its job list: jobs.jsonl, one job per line, each one process that
// writes its outputs atomically. Every producer of many renders (knitfarm sweep, knitbench
// generate --manifest) writes this format, so the same backends run them all.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace knit::farm {

/// One job: a command run with the farm directory as its working directory. Paths in it are
/// relative to the farm directory, so a farm can move (or be mounted elsewhere on a node).
struct Job {
  std::string id;                    ///< unique, also the stem of its state and log files
  std::vector<std::string> command;  ///< argv; a bare argv[0] names a tool beside knitfarm, else PATH
  std::vector<std::string> inputs;   ///< files the command reads
  std::vector<std::string> outputs;  ///< files the command writes (each atomically)
  /// The outputs whose metadata carries scene_hash (EXR/PNG attribute knit:scene_hash, JSON key
  /// "scene_hash"); the others are checked for existence. Each hash-carrying output is
  /// committed after the plain ones it belongs with.
  std::vector<std::string> hashedOutputs;
  std::string sceneHash;              ///< 16 hex digits, as knitrender writes knit:scene_hash
  nlohmann::json params = nlohmann::json::object();  ///< the varied values: JSON pointer -> value
  std::string threadsFlag;            ///< option that sets the command's thread count ("" if none)
  double samples = 0;                 ///< path samples the job traces (spp x pixels), 0 if unknown
};

inline const char* kManifestName = "jobs.jsonl";

nlohmann::json toJson(const Job& job);
/// `where` names the line in errors ("jobs.jsonl:3").
Job jobFromJson(const nlohmann::json& j, const std::string& file, const std::string& where);

/// Reads FARMDIR/jobs.jsonl; throws knit::InputError naming the line of a bad entry or a
/// duplicate id.
std::vector<Job> readManifest(const std::filesystem::path& farmDir);
/// Writes FARMDIR/jobs.jsonl atomically.
void writeManifest(const std::filesystem::path& farmDir, const std::vector<Job>& jobs);

/// The scene hash as 16 hex digits (the form of the knit:scene_hash attribute).
std::string hashHex(uint64_t hash);

}  // namespace knit::farm
