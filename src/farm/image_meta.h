// String metadata of EXR and PNG files read from their headers alone, without an image
// library: the farm's done check reads knit:scene_hash of every output, and the runner that
// does it starts once per job, so it links nothing heavy.
#pragma once

#include <filesystem>
#include <string>

namespace knit::farm {

/// The string attribute `name` of an OpenEXR file (its first part's header, as "The OpenEXR
/// File Layout" describes it) or the tEXt chunk `name` of a PNG (PNG spec 11.3.4.3); "" when
/// absent, or when the file is neither or is damaged.
std::string imageStringAttribute(const std::filesystem::path& file, const std::string& name);

}  // namespace knit::farm
