#include "hdf5_handle.h"

namespace rarbot::h5 {

using Kind = BufferError::Kind;

std::recursive_mutex& Mutex() {
  static std::recursive_mutex mutex;
  return mutex;
}

void Quiet() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

namespace {
herr_t CollectError(unsigned n, const H5E_error2_t* err, void* data) {
  auto* out = static_cast<std::string*>(data);
  if (n < 3 && err->desc && *err->desc) {  // the outermost calls say what failed, enough
    if (!out->empty()) *out += "; ";
    *out += err->desc;
  }
  return 0;
}

std::string HdfError(const std::string& fallback) {
  std::string stack = ErrorStack();
  return stack.empty() ? fallback : "HDF5 error: " + stack;
}
}  // namespace

std::string ErrorStack() {
  std::string out;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, CollectError, &out);
  H5Eclear2(H5E_DEFAULT);
  return out;
}

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    Reset();
    id_ = o.id_;
    type_ = o.type_;
    o.id_ = H5I_INVALID_HID;
  }
  return *this;
}

namespace {
herr_t CloseId(hid_t id, Handle::Type type) {
  switch (type) {
    case Handle::Type::kFile:
      return H5Fclose(id);
    case Handle::Type::kGroup:
      return H5Gclose(id);
    case Handle::Type::kDataset:
      return H5Dclose(id);
    case Handle::Type::kDataspace:
      return H5Sclose(id);
    case Handle::Type::kDatatype:
      return H5Tclose(id);
    case Handle::Type::kAttribute:
      return H5Aclose(id);
    case Handle::Type::kPlist:
      return H5Pclose(id);
  }
  return -1;
}
}  // namespace

void Handle::Reset() {
  if (id_ >= 0) {
    CloseId(id_, type_);
    H5Eclear2(H5E_DEFAULT);
  }
  id_ = H5I_INVALID_HID;
}

void Handle::Close(const std::string& file, const std::string& field) {
  if (id_ < 0) return;
  hid_t id = id_;
  id_ = H5I_INVALID_HID;
  if (CloseId(id, type_) < 0)
    throw BufferError(Kind::kIo, file, field, "a clean close", HdfError("close failed"));
}

Handle Check(hid_t id, Handle::Type type, const std::string& file, const std::string& field,
             const std::string& expected, Kind kind) {
  if (id < 0) throw BufferError(kind, file, field, expected, HdfError("failure"));
  return Handle(id, type);
}

void CheckStatus(herr_t status, const std::string& file, const std::string& field,
                 const std::string& expected, Kind kind) {
  if (status < 0) throw BufferError(kind, file, field, expected, HdfError("failure"));
}

File CreateFile(const std::filesystem::path& path) {
  Quiet();
  File f{{}, path.string()};
  f.handle = Check(H5Fcreate(f.path.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT),
                   Handle::Type::kFile, f.path, "file", "a new HDF5 file", Kind::kIo);
  return f;
}

File OpenFileReadOnly(const std::filesystem::path& path) {
  Quiet();
  File f{{}, path.string()};
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw BufferError(Kind::kCorrupt, f.path, "file", "an existing HDF5 file", "missing");
  f.handle = Check(H5Fopen(f.path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), Handle::Type::kFile,
                   f.path, "file", "a readable HDF5 file");
  return f;
}

Handle CreateGroup(const File& f, const std::string& name) {
  return Check(H5Gcreate2(f.handle, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
               Handle::Type::kGroup, f.path, name, "a new group", Kind::kIo);
}

// True if every component of `name` exists (H5Lexists fails on missing intermediate groups).
bool HasObject(const File& f, const std::string& name) {
  std::string prefix;
  size_t start = 0;
  while (start <= name.size()) {
    size_t slash = name.find('/', start);
    prefix = name.substr(0, slash);
    if (H5Lexists(f.handle, prefix.c_str(), H5P_DEFAULT) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      return false;
    }
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return true;
}

Handle OpenObject(const File& f, const std::string& name) {
  if (!HasObject(f, name))
    throw BufferError(Kind::kCorrupt, f.path, name, "a group or dataset", "missing");
  hid_t id = H5Oopen(f.handle, name.c_str(), H5P_DEFAULT);
  if (id < 0)
    throw BufferError(Kind::kCorrupt, f.path, name, "a readable object", HdfError("failure"));
  H5I_type_t type = H5Iget_type(id);
  if (type == H5I_GROUP) return Handle(id, Handle::Type::kGroup);
  if (type == H5I_DATASET) return Handle(id, Handle::Type::kDataset);
  H5Oclose(id);
  throw BufferError(Kind::kCorrupt, f.path, name, "a group or dataset", "another object type");
}

bool HasAttribute(const File& f, hid_t obj, const std::string& name) {
  htri_t r = H5Aexists(obj, name.c_str());
  if (r < 0)
    throw BufferError(Kind::kCorrupt, f.path, "@" + name, "readable attributes",
                      HdfError("failure"));
  return r > 0;
}

namespace {
std::string AttrField(const std::string& where, const std::string& name) {
  return where + "@" + name;
}

Handle ScalarSpace(const File& f, const std::string& field) {
  return Check(H5Screate(H5S_SCALAR), Handle::Type::kDataspace, f.path, field, "a dataspace",
               Kind::kIo);
}

void WriteAttribute(const File& f, hid_t obj, const std::string& name, hid_t type,
                    const void* value) {
  const std::string field = AttrField("", name);
  Handle space = ScalarSpace(f, field);
  Handle attr = Check(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT),
                      Handle::Type::kAttribute, f.path, field, "a new attribute", Kind::kIo);
  CheckStatus(H5Awrite(attr, type, value), f.path, field, "a written attribute", Kind::kIo);
}

// Opens a one-element attribute of the given class; returns (attribute, file type).
std::pair<Handle, Handle> OpenScalarAttribute(const File& f, hid_t obj, const std::string& where,
                                              const std::string& name, H5T_class_t cls,
                                              const char* what) {
  const std::string field = AttrField(where, name);
  if (!HasAttribute(f, obj, name))
    throw BufferError(Kind::kCorrupt, f.path, field, what, "missing");
  Handle attr =
      Check(H5Aopen(obj, name.c_str(), H5P_DEFAULT), Handle::Type::kAttribute, f.path, field, what);
  Handle type = Check(H5Aget_type(attr), Handle::Type::kDatatype, f.path, field, what);
  Handle space = Check(H5Aget_space(attr), Handle::Type::kDataspace, f.path, field, what);
  hssize_t n = H5Sget_simple_extent_npoints(space);
  H5T_class_t got = H5Tget_class(type);
  bool ok = got == cls || (cls == H5T_FLOAT && got == H5T_INTEGER);
  if (n != 1 || !ok) {
    H5Eclear2(H5E_DEFAULT);
    throw BufferError(Kind::kCorrupt, f.path, field, what,
                      "an attribute of class " + std::to_string(static_cast<int>(got)) + " with " +
                          std::to_string(n) + " elements");
  }
  return {std::move(attr), std::move(type)};
}
}  // namespace

void WriteStringAttribute(const File& f, hid_t obj, const std::string& name,
                          const std::string& value) {
  // Variable-length UTF-8, what h5py writes for a Python str (and reads back as str).
  Handle type = Check(H5Tcopy(H5T_C_S1), Handle::Type::kDatatype, f.path, "@" + name,
                      "a string type", Kind::kIo);
  CheckStatus(H5Tset_size(type, H5T_VARIABLE), f.path, "@" + name, "a string type", Kind::kIo);
  CheckStatus(H5Tset_cset(type, H5T_CSET_UTF8), f.path, "@" + name, "a string type", Kind::kIo);
  const char* p = value.c_str();
  WriteAttribute(f, obj, name, type, &p);
}

void WriteInt64Attribute(const File& f, hid_t obj, const std::string& name, std::int64_t value) {
  WriteAttribute(f, obj, name, H5T_NATIVE_INT64, &value);
}

void WriteDoubleAttribute(const File& f, hid_t obj, const std::string& name, double value) {
  WriteAttribute(f, obj, name, H5T_NATIVE_DOUBLE, &value);
}

namespace {
// Strict UTF-8 (no overlongs, surrogates or code points past U+10FFFF): what h5py and Python
// accept, so a damaged attribute is reported here rather than failing later in a decoder.
bool IsUtf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = p[i];
    size_t len = c < 0x80           ? 1
                 : (c >> 5) == 0x6  ? 2
                 : (c >> 4) == 0xE  ? 3
                 : (c >> 3) == 0x1E ? 4
                                    : 0;
    if (len == 0 || i + len > n) return false;
    unsigned cp = len == 1 ? c : c & (0x7F >> len);
    for (size_t k = 1; k < len; ++k) {
      if ((p[i + k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (p[i + k] & 0x3F);
    }
    static constexpr unsigned kMin[] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMin[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

std::string CheckedUtf8(const File& f, const std::string& field, std::string s) {
  if (!IsUtf8(s))
    throw BufferError(Kind::kCorrupt, f.path, field, "UTF-8 text",
                      std::to_string(s.size()) + " bytes that are not");
  return s;
}
}  // namespace

std::string ReadStringAttribute(const File& f, hid_t obj, const std::string& where,
                                const std::string& name) {
  const std::string field = AttrField(where, name);
  auto [attr, ftype] = OpenScalarAttribute(f, obj, where, name, H5T_STRING, "a string attribute");
  htri_t variable = H5Tis_variable_str(ftype);
  if (variable < 0)
    throw BufferError(Kind::kCorrupt, f.path, field, "a string attribute", HdfError("bad type"));
  if (variable) {
    Handle mem = Check(H5Tcopy(H5T_C_S1), Handle::Type::kDatatype, f.path, field, "a string type",
                       Kind::kIo);
    CheckStatus(H5Tset_size(mem, H5T_VARIABLE), f.path, field, "a string type", Kind::kIo);
    CheckStatus(H5Tset_cset(mem, H5Tget_cset(ftype)), f.path, field, "a string type");
    char* p = nullptr;
    CheckStatus(H5Aread(attr, mem, &p), f.path, field, "a readable string attribute");
    std::string out = p ? p : "";
    H5free_memory(p);
    return CheckedUtf8(f, field, std::move(out));
  }
  size_t size = H5Tget_size(ftype);
  if (size == 0 || size > (64u << 20))
    throw BufferError(Kind::kCorrupt, f.path, field, "a string attribute of sane size",
                      std::to_string(size));
  std::string out(size, '\0');
  CheckStatus(H5Aread(attr, ftype, out.data()), f.path, field, "a readable string attribute");
  out.resize(out.find('\0') == std::string::npos ? out.size() : out.find('\0'));
  return CheckedUtf8(f, field, std::move(out));
}

std::int64_t ReadInt64Attribute(const File& f, hid_t obj, const std::string& where,
                                const std::string& name) {
  auto [attr, ftype] =
      OpenScalarAttribute(f, obj, where, name, H5T_INTEGER, "an integer attribute");
  std::int64_t v = 0;
  CheckStatus(H5Aread(attr, H5T_NATIVE_INT64, &v), f.path, AttrField(where, name),
              "a readable integer attribute");
  return v;
}

double ReadDoubleAttribute(const File& f, hid_t obj, const std::string& where,
                           const std::string& name) {
  auto [attr, ftype] = OpenScalarAttribute(f, obj, where, name, H5T_FLOAT, "a number attribute");
  double v = 0;
  CheckStatus(H5Aread(attr, H5T_NATIVE_DOUBLE, &v), f.path, AttrField(where, name),
              "a readable number attribute");
  return v;
}

namespace {
hid_t NativeType(Dtype t) {
  switch (t) {
    case Dtype::kU8:
      return H5T_NATIVE_UINT8;
    case Dtype::kF32:
      return H5T_NATIVE_FLOAT;
    case Dtype::kF64:
      return H5T_NATIVE_DOUBLE;
  }
  return H5T_NATIVE_UINT8;
}
}  // namespace

const char* DtypeName(Dtype t) {
  switch (t) {
    case Dtype::kU8:
      return "uint8";
    case Dtype::kF32:
      return "float32";
    case Dtype::kF64:
      return "float64";
  }
  return "?";
}

void WriteDataset(const File& f, const std::string& name, Dtype type,
                  const std::vector<hsize_t>& dims, const void* data,
                  const DatasetOptions& options) {
  Handle space = Check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                       Handle::Type::kDataspace, f.path, name, "a dataspace", Kind::kIo);
  Handle dcpl = Check(H5Pcreate(H5P_DATASET_CREATE), Handle::Type::kPlist, f.path, name,
                      "a property list", Kind::kIo);
  if (!options.chunk.empty()) {
    CheckStatus(H5Pset_chunk(dcpl, static_cast<int>(options.chunk.size()), options.chunk.data()),
                f.path, name, "valid chunk dims", Kind::kShape);
    // The filter order h5py uses: shuffle, deflate, then the checksum over the stored bytes.
    if (options.gzip_level > 0) {
      CheckStatus(H5Pset_shuffle(dcpl), f.path, name, "the shuffle filter", Kind::kIo);
      CheckStatus(H5Pset_deflate(dcpl, static_cast<unsigned>(options.gzip_level)), f.path, name,
                  "gzip", Kind::kIo);
    }
    if (options.fletcher32)
      CheckStatus(H5Pset_fletcher32(dcpl), f.path, name, "fletcher32", Kind::kIo);
  }
  // Little-endian on disk whatever the host, as numpy/h5py write it on x86 and ARM.
  hid_t file_type = type == Dtype::kU8    ? H5T_STD_U8LE
                    : type == Dtype::kF32 ? H5T_IEEE_F32LE
                                          : H5T_IEEE_F64LE;
  Handle ds =
      Check(H5Dcreate2(f.handle, name.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
            Handle::Type::kDataset, f.path, name, "a new dataset", Kind::kIo);
  CheckStatus(H5Dwrite(ds, NativeType(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), f.path, name,
              "a written dataset", Kind::kIo);
}

std::vector<hsize_t> DatasetDims(const File& f, const std::string& name, Dtype type) {
  Handle obj = OpenObject(f, name);
  if (H5Iget_type(obj) != H5I_DATASET)
    throw BufferError(Kind::kCorrupt, f.path, name, "a dataset", "a group");
  Handle ftype = Check(H5Dget_type(obj), Handle::Type::kDatatype, f.path, name, "a dataset type");
  H5T_class_t cls = H5Tget_class(ftype);
  size_t size = H5Tget_size(ftype);
  bool ok = type == Dtype::kU8
                ? (cls == H5T_INTEGER && size == 1 && H5Tget_sign(ftype) == H5T_SGN_NONE)
                : (cls == H5T_FLOAT && size == (type == Dtype::kF32 ? 4u : 8u));
  if (!ok) {
    H5Eclear2(H5E_DEFAULT);
    throw BufferError(Kind::kShape, f.path, name, std::string("dtype ") + DtypeName(type),
                      "HDF5 class " + std::to_string(static_cast<int>(cls)) + " of " +
                          std::to_string(size) + " bytes");
  }
  Handle space = Check(H5Dget_space(obj), Handle::Type::kDataspace, f.path, name, "a dataspace");
  int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0 || rank > 8)
    throw BufferError(Kind::kCorrupt, f.path, name, "a simple dataspace", HdfError("bad rank"));
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  CheckStatus(H5Sget_simple_extent_dims(space, dims.data(), nullptr), f.path, name,
              "a simple dataspace");
  return dims;
}

void ReadDataset(const File& f, const std::string& name, Dtype type, void* out) {
  Handle obj = OpenObject(f, name);
  CheckStatus(H5Dread(obj, NativeType(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, out), f.path, name,
              "readable data (checksum, size)");
}

namespace {
herr_t CollectName(hid_t, const char* name, const H5L_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}
}  // namespace

std::vector<std::string> ListGroup(const File& f, const std::string& group) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  CheckStatus(H5Literate_by_name(f.handle, group.c_str(), H5_INDEX_NAME, H5_ITER_INC, &idx,
                                 CollectName, &names, H5P_DEFAULT),
              f.path, group, "a listable group");
  return names;
}

}  // namespace rarbot::h5
