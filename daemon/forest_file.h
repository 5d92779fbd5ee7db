// The random-forest model file (docs/FOREST_FORMAT.md): magic, version, model
// kind, the feature-layout parameters the model was trained with, the flat
// nodes and a CRC-32 over everything. Load time only: allocates freely.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "algo/random_forest.h"

namespace gazed::daemon {

inline constexpr char kForestMagic[8] = { 'G', 'Z', 'F', 'O', 'R', 'E', 'S', 'T' };
inline constexpr std::uint32_t kForestFormatVersion = 1;
// Longest kind, key or value string the format allows.
inline constexpr std::size_t kForestMaxStringBytes = 4096;

// Feature-layout parameters (e.g. "patch_size" -> "32"), so a caller can check
// that a model matches the features it computes. Sorted by key: the same
// model and parameters give the same bytes.
using ForestParams = std::map<std::string, std::string>;

// Writes model (which must pass validate()) with its kind (e.g. "iris-pixel",
// "eye-close") and params to path, through path + ".tmp" and a rename, so a
// reader never sees half a file. On failure returns false and sets error to
// a message naming the file.
bool save_forest(const std::string &path, const algo::ForestModel &model, const std::string &kind,
		 const ForestParams &params, std::string &error);

// Reads path into out and params_out. Fails, with an error naming the file and
// what is wrong, on: a missing or unreadable file, a truncated file (or bytes
// after the end), a wrong magic, an unsupported version, a checksum mismatch,
// a kind other than expected_kind, or a model failing validate(). out and
// params_out are changed only on success.
bool load_forest(const std::string &path, algo::ForestModel &out, const std::string &expected_kind,
		 ForestParams &params_out, std::string &error);

} // namespace gazed::daemon
