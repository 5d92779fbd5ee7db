#include "daemon/forest_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <span>
#include <vector>

#include "hal/replay/recording.h"

namespace gazed::daemon {

namespace {

// magic, version, file size: what is checked before anything else.
constexpr std::size_t kFixedHeaderBytes = 8 + 4 + 8;
constexpr std::size_t kNodeBytes = 16;
constexpr std::size_t kCrcBytes = 4;

class Writer {
public:
	void u16(std::uint16_t v)
	{
		for (int i = 0; i < 2; ++i)
			bytes.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
	}
	void u32(std::uint32_t v)
	{
		for (int i = 0; i < 4; ++i)
			bytes.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
	}
	void u64(std::uint64_t v)
	{
		for (int i = 0; i < 8; ++i)
			bytes.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
	}
	void string(const std::string &s)
	{
		u32(static_cast<std::uint32_t>(s.size()));
		bytes.insert(bytes.end(), s.begin(), s.end());
	}

	std::vector<std::uint8_t> bytes;
};

// Bounds-checked little-endian reads; the first failure names what was being
// read and where.
class Reader {
public:
	explicit Reader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}

	bool need(std::size_t n, const char *what)
	{
		if (failed_.empty() && bytes_.size() - offset_ < n)
			failed_ = std::string("truncated: ") + what + " at offset " +
				  std::to_string(offset_) + " needs " + std::to_string(n) +
				  " bytes, " + std::to_string(bytes_.size() - offset_) + " left";
		return failed_.empty();
	}
	std::uint64_t uint(int size, const char *what)
	{
		if (!need(size, what))
			return 0;
		std::uint64_t v = 0;
		for (int i = 0; i < size; ++i)
			v |= static_cast<std::uint64_t>(bytes_[offset_ + i]) << (8 * i);
		offset_ += size;
		return v;
	}
	std::uint16_t u16(const char *what) { return static_cast<std::uint16_t>(uint(2, what)); }
	std::uint32_t u32(const char *what) { return static_cast<std::uint32_t>(uint(4, what)); }
	std::uint64_t u64(const char *what) { return uint(8, what); }
	std::string string(const char *what)
	{
		const std::uint32_t size = u32(what);
		if (!failed_.empty())
			return {};
		if (size > kForestMaxStringBytes) {
			failed_ = std::string(what) + " at offset " + std::to_string(offset_ - 4) +
				  " is " + std::to_string(size) +
				  " bytes, more than the format allows";
			return {};
		}
		if (!need(size, what))
			return {};
		std::string s(reinterpret_cast<const char *>(bytes_.data() + offset_), size);
		offset_ += size;
		return s;
	}

	const std::string &failed() const { return failed_; }
	std::size_t offset() const { return offset_; }
	std::size_t left() const { return bytes_.size() - offset_; }

private:
	std::span<const std::uint8_t> bytes_;
	std::size_t offset_ = 0;
	std::string failed_;
};

std::string hex32(std::uint32_t v)
{
	char text[16];
	std::snprintf(text, sizeof(text), "0x%08x", v);
	return text;
}

} // namespace

bool save_forest(const std::string &path, const algo::ForestModel &model, const std::string &kind,
		 const ForestParams &params, std::string &error)
{
	const std::string where = path + ": ";
	std::string invalid;
	if (!model.validate(invalid)) {
		error = where + "refusing to save an invalid forest: " + invalid;
		return false;
	}
	if (kind.empty() || kind.size() > kForestMaxStringBytes) {
		error = where + "model kind must be 1.." + std::to_string(kForestMaxStringBytes) +
			" bytes";
		return false;
	}
	for (const auto &[key, value] : params) {
		if (key.empty() || key.size() > kForestMaxStringBytes ||
		    value.size() > kForestMaxStringBytes) {
			error = where + "parameter '" + key + "': key must be 1.." +
				std::to_string(kForestMaxStringBytes) +
				" bytes, value at most that";
			return false;
		}
	}

	Writer w;
	w.bytes.insert(w.bytes.end(), std::begin(kForestMagic), std::end(kForestMagic));
	w.u32(kForestFormatVersion);
	w.u64(0);	// file size, patched below
	w.string(kind);
	w.u32(static_cast<std::uint32_t>(params.size()));
	for (const auto &[key, value] : params) {
		w.string(key);
		w.string(value);
	}
	w.u32(static_cast<std::uint32_t>(model.num_trees));
	w.u32(static_cast<std::uint32_t>(model.max_depth));
	w.u32(static_cast<std::uint32_t>(model.num_features));
	w.u32(static_cast<std::uint32_t>(model.nodes.size()));
	for (const std::uint32_t root : model.tree_roots)
		w.u32(root);
	for (const algo::ForestNode &node : model.nodes) {
		w.u32(node.left);
		w.u32(node.right);
		w.u16(node.feature);
		w.u16(static_cast<std::uint16_t>(node.threshold));
		w.u32(node.probability_q16);
	}
	const std::uint64_t size = w.bytes.size() + kCrcBytes;
	for (int i = 0; i < 8; ++i)
		w.bytes[12 + i] = static_cast<std::uint8_t>(size >> (8 * i));
	w.u32(hal::crc32(w.bytes));

	const std::string temporary = path + ".tmp";
	{
		std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
		if (!file) {
			error = where + "cannot create " + temporary + ": " + std::strerror(errno);
			return false;
		}
		file.write(reinterpret_cast<const char *>(w.bytes.data()),
			   static_cast<std::streamsize>(w.bytes.size()));
		file.flush();
		if (!file) {
			error = where + "cannot write " + temporary + ": " + std::strerror(errno);
			std::remove(temporary.c_str());
			return false;
		}
	}
	if (std::rename(temporary.c_str(), path.c_str()) != 0) {
		error = where + "cannot rename " + temporary + ": " + std::strerror(errno);
		std::remove(temporary.c_str());
		return false;
	}
	return true;
}

bool load_forest(const std::string &path, algo::ForestModel &out, const std::string &expected_kind,
		 ForestParams &params_out, std::string &error)
{
	const std::string where = path + ": ";
	std::ifstream file(path, std::ios::binary);
	if (!file) {
		const int error_number = errno;
		error = where;
		error += error_number == ENOENT ? std::string("no such file")
						: std::string("cannot be read: ") +
							  std::strerror(error_number);
		return false;
	}
	const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(file)),
					      std::istreambuf_iterator<char>());
	if (file.bad()) {
		error = where + "read error: " + std::strerror(errno);
		return false;
	}
	if (bytes.size() >= sizeof(kForestMagic) &&
	    std::memcmp(bytes.data(), kForestMagic, sizeof(kForestMagic)) != 0) {
		error = where + "not a gazed forest file (wrong magic, expected \"GZFOREST\")";
		return false;
	}
	Reader r(bytes);
	r.need(kFixedHeaderBytes + kCrcBytes, "file header");
	if (!r.failed().empty()) {
		error = where + r.failed();
		return false;
	}
	r.uint(8, "magic");
	const std::uint32_t version = r.u32("version");
	if (version != kForestFormatVersion) {
		error = where + "unsupported format version " + std::to_string(version) +
			" (this build reads version " + std::to_string(kForestFormatVersion) + ")";
		return false;
	}
	const std::uint64_t declared_size = r.u64("file size");
	if (declared_size != bytes.size()) {
		error = where;
		error += declared_size > bytes.size() ? "truncated: " : "trailing bytes: ";
		error += "the header says " + std::to_string(declared_size) +
			 " bytes, the file has " + std::to_string(bytes.size());
		return false;
	}
	const std::size_t body = bytes.size() - kCrcBytes;
	std::uint32_t stored_crc = 0;
	for (int i = 0; i < 4; ++i)
		stored_crc |= static_cast<std::uint32_t>(bytes[body + i]) << (8 * i);
	const std::uint32_t computed_crc = hal::crc32({ bytes.data(), body });
	if (stored_crc != computed_crc) {
		error = where + "checksum mismatch (stored " + hex32(stored_crc) + ", computed " +
			hex32(computed_crc) + "): the file is corrupt";
		return false;
	}

	const std::string kind = r.string("model kind");
	ForestParams params;
	const std::uint32_t param_count = r.u32("parameter count");
	for (std::uint32_t i = 0; i < param_count && r.failed().empty(); ++i) {
		std::string key = r.string("parameter key");
		std::string value = r.string("parameter value");
		if (!r.failed().empty())
			break;
		if (!params.emplace(std::move(key), std::move(value)).second) {
			error = where + "parameter " + std::to_string(i) + " repeats a key";
			return false;
		}
	}
	algo::ForestModel model;
	model.num_trees = static_cast<int>(r.u32("num_trees"));
	model.max_depth = static_cast<int>(r.u32("max_depth"));
	model.num_features = static_cast<int>(r.u32("num_features"));
	const std::uint32_t node_count = r.u32("node count");
	if (!r.failed().empty()) {
		error = where + r.failed();
		return false;
	}
	if (kind != expected_kind) {
		error = where + "model kind is \"" + kind + "\", expected \"" + expected_kind +
			"\"";
		return false;
	}
	// The counts must fill exactly what is left before the checksum.
	const std::uint64_t expected_rest = static_cast<std::uint64_t>(model.num_trees) * 4 +
					    std::uint64_t(node_count) * kNodeBytes + kCrcBytes;
	if (model.num_trees < 0 || expected_rest != r.left()) {
		error = where + "counts (" + std::to_string(model.num_trees) + " trees, " +
			std::to_string(node_count) + " nodes) do not match the " +
			std::to_string(r.left()) + " bytes left";
		return false;
	}
	model.tree_roots.resize(static_cast<std::size_t>(model.num_trees));
	for (std::uint32_t &root : model.tree_roots)
		root = r.u32("tree root");
	model.nodes.resize(node_count);
	for (algo::ForestNode &node : model.nodes) {
		node.left = r.u32("node");
		node.right = r.u32("node");
		node.feature = r.u16("node");
		node.threshold = static_cast<std::int16_t>(r.u16("node"));
		node.probability_q16 = r.u32("node");
	}
	if (!r.failed().empty()) {
		error = where + r.failed();
		return false;
	}
	std::string invalid;
	if (!model.validate(invalid)) {
		error = where + "invalid forest: " + invalid;
		return false;
	}
	out = std::move(model);
	params_out = std::move(params);
	return true;
}

} // namespace gazed::daemon
