// A small RAII layer over the HDF5 C API for the buffer: owned ids, typed attributes and
// whole-dataset reads/writes with shape and dtype checks. HDF5's automatic error printing is
// switched off; every failure becomes a BufferError naming the file and the field, with the
// HDF5 error stack's description appended.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "rarbot/buffer.h"

namespace rarbot::h5 {

// The Debian libhdf5 is built without thread safety: every buffer entry point holds this.
std::recursive_mutex& Mutex();

// Silences HDF5's error printing (idempotent); called by every function below.
void Quiet();

// The current HDF5 error stack as one line ("" when empty).
std::string ErrorStack();

// An owned hid_t, closed with the matching H5*close.
class Handle {
 public:
  enum class Type { kFile, kGroup, kDataset, kDataspace, kDatatype, kAttribute, kPlist };
  Handle() = default;
  Handle(hid_t id, Type type) : id_(id), type_(type) {}
  Handle(Handle&& o) noexcept : id_(o.id_), type_(o.type_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { Reset(); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }  // NOLINT: handles pass to the C API as ids
  bool valid() const { return id_ >= 0; }
  void Reset();
  // Closes now and reports failure (files: data that could not be flushed).
  void Close(const std::string& file, const std::string& field);

 private:
  hid_t id_ = H5I_INVALID_HID;
  Type type_ = Type::kFile;
};

// Throws BufferError(kind, file, field, expected, <HDF5 error stack>) when id < 0.
Handle Check(hid_t id, Handle::Type type, const std::string& file, const std::string& field,
             const std::string& expected, BufferError::Kind kind = BufferError::Kind::kCorrupt);
void CheckStatus(herr_t status, const std::string& file, const std::string& field,
                 const std::string& expected, BufferError::Kind kind = BufferError::Kind::kCorrupt);

// An open file; `path` is kept for error messages.
struct File {
  Handle handle;
  std::string path;
};
File CreateFile(const std::filesystem::path& path);  // fails if it exists
File OpenFileReadOnly(const std::filesystem::path& path);

Handle CreateGroup(const File& f, const std::string& name);
Handle OpenObject(const File& f, const std::string& name);  // group or dataset, kCorrupt if missing
// Whether a group or dataset `name` exists (missing intermediate groups: false).
bool HasObject(const File& f, const std::string& name);

bool HasAttribute(const File& f, hid_t obj, const std::string& name);
void WriteStringAttribute(const File& f, hid_t obj, const std::string& name,
                          const std::string& value);
void WriteInt64Attribute(const File& f, hid_t obj, const std::string& name, std::int64_t value);
void WriteDoubleAttribute(const File& f, hid_t obj, const std::string& name, double value);
// `where` prefixes the field in errors ("" for the root, "trajectory" for a group).
std::string ReadStringAttribute(const File& f, hid_t obj, const std::string& where,
                                const std::string& name);
std::int64_t ReadInt64Attribute(const File& f, hid_t obj, const std::string& where,
                                const std::string& name);
double ReadDoubleAttribute(const File& f, hid_t obj, const std::string& where,
                           const std::string& name);

// Element types the buffer stores, as (HDF5 class, size, native memory type).
enum class Dtype { kU8, kF32, kF64 };
const char* DtypeName(Dtype t);

struct DatasetOptions {
  std::vector<hsize_t> chunk;  // empty: contiguous
  int gzip_level = 0;          // 0: off; >0 adds shuffle + deflate
  bool fletcher32 = false;     // per-chunk checksum (needs chunk)
};
void WriteDataset(const File& f, const std::string& name, Dtype type,
                  const std::vector<hsize_t>& dims, const void* data,
                  const DatasetOptions& options = {});

// The dims of a dataset after checking its element type (kShape error if it differs).
std::vector<hsize_t> DatasetDims(const File& f, const std::string& name, Dtype type);
// Reads a whole dataset into `out` (sized by the caller to the product of `dims`).
void ReadDataset(const File& f, const std::string& name, Dtype type, void* out);

// Names of the links of a group (the root is "/").
std::vector<std::string> ListGroup(const File& f, const std::string& group);

}  // namespace rarbot::h5
