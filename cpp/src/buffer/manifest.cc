#include "manifest.h"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "file_ops.h"
#include "rarbot/buffer_schema.h"

namespace rarbot::manifest {

using Kind = BufferError::Kind;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {
std::string K(std::string_view s) { return std::string(s); }

std::string TypeName(const json& j) {
  return j.is_null() ? "missing" : std::string(j.type_name()) + " " + j.dump().substr(0, 60);
}

std::string GetString(const std::string& file, const json& e, const std::string& where,
                      std::string_view key) {
  auto it = e.find(K(key));
  if (it == e.end() || !it->is_string() || it->get<std::string>().empty())
    throw BufferError(Kind::kCorrupt, file, where + "." + K(key), "a non-empty string",
                      it == e.end() ? "missing" : TypeName(*it));
  return it->get<std::string>();
}

std::int64_t GetInt(const std::string& file, const json& e, const std::string& where,
                    std::string_view key) {
  auto it = e.find(K(key));
  if (it == e.end() || !it->is_number_integer() || it->get<std::int64_t>() < 0)
    throw BufferError(Kind::kCorrupt, file, where + "." + K(key), "a non-negative integer",
                      it == e.end() ? "missing" : TypeName(*it));
  return it->get<std::int64_t>();
}
}  // namespace

std::optional<long> DemoIndex(const std::string& name) {
  static const std::regex re("^demo_([0-9]{5,9})$");
  std::smatch m;
  if (!std::regex_match(name, m, re)) return std::nullopt;
  return std::stol(m[1].str());
}

std::string DemoName(long index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%s%0*ld", schema::kDemoNamePrefix.data(),
                schema::kDemoNameDigits, index);
  return buf;
}

std::vector<DemoEntry> Read(const fs::path& dir) {
  const fs::path path = dir / schema::kManifestName;
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw BufferError(Kind::kNotFound, file, "file", "a buffer manifest (create the buffer first)",
                      "missing");
  json doc = json::parse(fileops::ReadFile(path), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded())
    throw BufferError(Kind::kCorrupt, file, "file", "valid JSON", "unparsable text");
  if (!doc.is_object())
    throw BufferError(Kind::kCorrupt, file, "file", "a JSON object", TypeName(doc));
  auto fmt = doc.find(K(schema::kManifestFormat));
  if (fmt == doc.end() || !fmt->is_string() || fmt->get<std::string>() != schema::kBufferFormat)
    throw BufferError(Kind::kCorrupt, file, K(schema::kManifestFormat),
                      "\"" + K(schema::kBufferFormat) + "\"",
                      fmt == doc.end() ? "missing" : TypeName(*fmt));
  auto ver = doc.find(K(schema::kManifestSchemaVersion));
  if (ver == doc.end() || !ver->is_number_integer() ||
      ver->get<std::int64_t>() != schema::kBufferSchemaVersion)
    throw BufferError(Kind::kSchemaVersion, file, K(schema::kManifestSchemaVersion),
                      std::to_string(schema::kBufferSchemaVersion),
                      ver == doc.end() ? "missing" : TypeName(*ver));
  auto demos = doc.find(K(schema::kManifestDemos));
  if (demos == doc.end() || !demos->is_array())
    throw BufferError(Kind::kCorrupt, file, K(schema::kManifestDemos), "a JSON list",
                      demos == doc.end() ? "missing" : TypeName(*demos));
  static const std::regex hex64("^[0-9a-f]{64}$");
  std::vector<DemoEntry> entries;
  std::set<std::string> seen;
  for (size_t i = 0; i < demos->size(); ++i) {
    const json& e = (*demos)[i];
    const std::string where = K(schema::kManifestDemos) + "[" + std::to_string(i) + "]";
    if (!e.is_object())
      throw BufferError(Kind::kCorrupt, file, where, "a JSON object", TypeName(e));
    DemoEntry d;
    d.name = GetString(file, e, where, schema::kEntryName);
    d.file = GetString(file, e, where, schema::kEntryFile);
    d.object_id = GetString(file, e, where, schema::kEntryObjectId);
    d.object_class = GetString(file, e, where, schema::kEntryObjectClass);
    d.task = GetString(file, e, where, schema::kEntryTask);
    d.split = GetString(file, e, where, schema::kEntrySplit);
    d.sha256 = GetString(file, e, where, schema::kEntrySha256);
    d.num_observations = GetInt(file, e, where, schema::kEntryNumObservations);
    d.image_height = static_cast<int>(GetInt(file, e, where, schema::kEntryImageHeight));
    d.image_width = static_cast<int>(GetInt(file, e, where, schema::kEntryImageWidth));
    if (!DemoIndex(d.name))
      throw BufferError(Kind::kCorrupt, file, where + "." + K(schema::kEntryName),
                        "demo_<5+ digits>", d.name);
    if (d.file != d.name + K(schema::kDemoSuffix))
      throw BufferError(Kind::kCorrupt, file, where + "." + K(schema::kEntryFile),
                        d.name + K(schema::kDemoSuffix), d.file);
    if (!std::regex_match(d.sha256, hex64))
      throw BufferError(Kind::kCorrupt, file, where + "." + K(schema::kEntrySha256),
                        "64 lowercase hex digits", d.sha256);
    if (!seen.insert(d.name).second)
      throw BufferError(Kind::kCorrupt, file, where + "." + K(schema::kEntryName), "unique names",
                        d.name + " twice");
    entries.push_back(std::move(d));
  }
  return entries;
}

void Write(const fs::path& dir, const std::vector<DemoEntry>& entries) {
  json demos = json::array();
  for (const DemoEntry& d : entries) {
    demos.push_back({{K(schema::kEntryName), d.name},
                     {K(schema::kEntryFile), d.file},
                     {K(schema::kEntryObjectId), d.object_id},
                     {K(schema::kEntryObjectClass), d.object_class},
                     {K(schema::kEntryTask), d.task},
                     {K(schema::kEntrySplit), d.split},
                     {K(schema::kEntryNumObservations), d.num_observations},
                     {K(schema::kEntryImageHeight), d.image_height},
                     {K(schema::kEntryImageWidth), d.image_width},
                     {K(schema::kEntrySha256), d.sha256}});
  }
  json doc = {{K(schema::kManifestFormat), K(schema::kBufferFormat)},
              {K(schema::kManifestSchemaVersion), schema::kBufferSchemaVersion},
              {K(schema::kManifestDemos), demos}};
  fileops::WriteFileAtomic(dir / schema::kManifestName, doc.dump(1) + "\n");
}

}  // namespace rarbot::manifest
