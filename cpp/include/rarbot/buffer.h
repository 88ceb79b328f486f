// The memory buffer (paper Sec. III-C): one demonstration per object, each holding the
// bottleneck pose and image, the alignment observations with their labels d^E, and the
// end-effector twists to replay. On disk (key strings in buffer_schema.h):
//
//   <buffer>/manifest.json            list of demonstrations (name, file, metadata, sha256)
//   <buffer>/demo_00000.h5            one HDF5 file per demonstration, written once
//   <buffer>/features/<enc>@<h12>.h5  encoder features per demo, beside the observations
//   <buffer>/.lock                    flock'ed by appenders (C++ and Python share it)
//
// Every write goes to a temporary file in the same directory, is fsync'ed, renamed into place
// and the directory fsync'ed, so a writer killed at any moment leaves every earlier
// demonstration readable and the manifest consistent. The Python package rarbot.buffer reads
// and writes the same files with h5py.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/image.h"

namespace rarbot {

// Any problem with a buffer: the message names the file, the field, what was expected and
// what was found.
class BufferError : public std::runtime_error {
 public:
  enum class Kind {
    kInvalid,        // bad value (NaN, range, name) in memory (Validate) or on disk
    kShape,          // wrong array size, shape or element type
    kCorrupt,        // unreadable / truncated / checksum mismatch
    kSchemaVersion,  // written by an unknown format version
    kIo,             // operating-system I/O failure (open, write, rename, fsync, lock)
    kNotFound,       // unknown demonstration name or feature key
  };
  BufferError(Kind kind, std::string file, std::string field, std::string expected,
              std::string got);
  Kind kind() const { return kind_; }
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& expected() const { return expected_; }
  const std::string& got() const { return got_; }

 private:
  Kind kind_;
  std::string file_, field_, expected_, got_;
};

// One demonstration. I = number of alignment observations, T = number of replay steps.
struct Demonstration {
  std::string object_id;
  std::string object_class;
  std::string task;
  std::string split;  // "train", "intra" or "inter"

  Pose4 bottleneck_pose;  // b^W
  RgbdImage bottleneck;   // the bottleneck observation (defines the image size H x W)

  std::vector<std::uint8_t> obs_rgb;  // I * H * W * 3, contiguous, HWC per image
  std::vector<float> obs_depth;       // I * H * W
  std::vector<Pose4> obs_pose;        // I, p_i^W
  std::vector<Pose4> obs_label;       // I, d^E_i (yaw frame of p_i)

  std::vector<Twist> traj_twist;     // T, end-effector frame
  std::vector<double> traj_gripper;  // T, in [0, 1]
  double dt = 0.05;                  // seconds per replay step
  // The wrist observation before each step's twist (the frames the baselines BC and VINN learn
  // from): T * H * W * 3 and T * H * W, HWC per image, or both empty (recorded without them, or
  // loaded with observations=false).
  std::vector<std::uint8_t> traj_rgb;
  std::vector<float> traj_depth;
  // The approach (optional, A steps): how the demonstrator reached b^W from where an episode
  // starts, recorded before the trajectory at the same dt: its twists and gripper commands and
  // the wrist observation before each step. Not replayed (the method aligns instead); the
  // baselines, which start from the episode's start pose, learn from it. Recorded only with the
  // trajectory's frames. Loaded with observations=false: the twists and gripper, no images.
  std::vector<Twist> approach_twist;       // A, end-effector frame
  std::vector<double> approach_gripper;    // A, in [0, 1]
  std::vector<std::uint8_t> approach_rgb;  // A * H * W * 3, or empty
  std::vector<float> approach_depth;       // A * H * W, or empty

  std::string attributes_json = "{}";  // free-form JSON object

  int height() const { return bottleneck.height; }
  int width() const { return bottleneck.width; }
  std::size_t num_observations() const { return obs_pose.size(); }
  std::size_t num_steps() const { return traj_twist.size(); }
  bool has_observations() const { return !obs_pose.empty() || !obs_rgb.empty(); }
  bool has_frames() const { return !traj_rgb.empty() || !traj_depth.empty(); }
  std::size_t num_approach_steps() const { return approach_twist.size(); }
  bool has_approach() const {
    return !approach_twist.empty() || !approach_gripper.empty() || !approach_rgb.empty() ||
           !approach_depth.empty();
  }

  // Throws BufferError (kInvalid) naming `source` (a file name or "<memory>") and the first
  // field that is inconsistent: sizes, finite values, gripper in [0, 1], dt > 0, split, JSON.
  // With observations=false the observation arrays and the frames must be empty and are not
  // checked; frames, when present, are T of the bottleneck's size with finite depths. An
  // approach has A >= 1 steps of finite twists and gripper commands in [0, 1], and (with
  // observations) A frames beside the trajectory's frames.
  void Validate(const std::string& source, bool observations = true) const;
};

// One line of manifest.json.
struct DemoEntry {
  std::string name;  // demo_00000
  std::string file;  // demo_00000.h5, relative to the buffer directory
  std::string object_id;
  std::string object_class;
  std::string task;
  std::string split;
  std::int64_t num_observations = 0;
  int image_height = 0;
  int image_width = 0;
  std::string sha256;  // of the whole file, hex
};

struct OpenOptions {
  bool skip_invalid = false;      // open the valid demos, report the others in Invalid()
  bool verify_checksums = false;  // also hash every listed file against the manifest sha256
};

struct WriteOptions {
  int gzip_level = 0;  // 0: no compression (fast); 1-9: gzip (+shuffle) on the images
  bool checksum =
      true;  // Fletcher-32 per chunk: flipped bytes fail on read (costs ~half the read speed)
};

struct InvalidDemo {
  std::string file;
  std::string reason;
};

// Features of one encoder over the whole buffer, in the row layout the runtime's index wants.
struct FeatureSet {
  std::string encoder;
  std::string weights_hash;
  int dim = 0;
  std::vector<std::string> demo_names;  // one per demo, the order of the rows below
  std::vector<float> obs;               // rows() x dim, row-major, demos concatenated
  std::vector<std::int32_t> row_demo;   // rows(): index into demo_names
  std::vector<std::int32_t> row_obs;    // rows(): observation index inside its demo
  std::vector<float> bottleneck;        // demo_names.size() x dim, row-major

  std::size_t rows() const { return row_demo.size(); }
  std::size_t num_demos() const { return demo_names.size(); }
  // Adds one demo's features (obs is num_obs x dim, row-major; bottleneck is dim).
  void Add(const std::string& demo, const std::vector<float>& demo_obs,
           const std::vector<float>& demo_bottleneck);
};

// Encoder features of the demonstrations' frames: one row per recorded step (the baselines'
// retrieval memory, VINN), each tagged with its demo and step.
struct FrameFeatureSet {
  std::string encoder;
  std::string weights_hash;
  int dim = 0;
  std::vector<std::string> demo_names;  // one per demo, the order of the rows below
  std::vector<float> frames;            // rows() x dim, row-major, demos concatenated
  std::vector<std::int32_t> row_demo;   // rows(): index into demo_names
  std::vector<std::int32_t> row_step;   // rows(): step index inside its segment (below)
  // rows(): 1 for a row of the demo's approach (row_step indexes approach/), 0 for its
  // trajectory's; empty = every row is the trajectory's (a set built without approaches).
  std::vector<std::uint8_t> row_approach;

  std::size_t rows() const { return row_demo.size(); }
  std::size_t num_demos() const { return demo_names.size(); }
  bool IsApproach(std::size_t row) const { return !row_approach.empty() && row_approach[row]; }
  // Adds one demo's frame features (T x dim, row-major; dim is set by the first call) and, for
  // a demo with an approach, its approach frames' (A x dim): A approach rows, then T.
  void Add(const std::string& demo, const std::vector<float>& demo_frames, int demo_dim,
           const std::vector<float>& demo_approach = {});
};

// "<encoder>@<first 12 hex of weights_hash>", the file stem under features/.
std::string FeatureKey(const std::string& encoder, const std::string& weights_hash);

class MemoryBuffer {
 public:
  // Creates the directory (and parents) with an empty manifest. Throws if it exists and is a
  // non-empty directory that is not already an empty buffer.
  static MemoryBuffer Create(const std::filesystem::path& dir);
  // Reads and checks the manifest and the header of every listed file. Files in the directory
  // that the manifest does not list (leftover temporaries) are ignored and reported by
  // Ignored(). A listed file that is missing or bad throws, or with skip_invalid is reported
  // in Invalid() and left out.
  static MemoryBuffer Open(const std::filesystem::path& dir, OpenOptions options = {});

  // Writes the demonstration as a new file, then the manifest; returns its name. Takes the
  // buffer's flock, so concurrent appenders (other processes, Python too) are safe.
  std::string Append(const Demonstration& demo, const WriteOptions& options = {});
  // Replaces the demonstration `name` by `demo` (e.g. a taught demonstration once collection
  // has added its observations): a new file and name in the old one's place in the manifest,
  // switched by one manifest write, so a reader sees the old demo or the new one, never
  // neither. The old file and its features are removed afterwards. Returns the new name.
  std::string Replace(const std::string& name, const Demonstration& demo,
                      const WriteOptions& options = {});

  std::vector<std::string> Names() const;
  const std::vector<DemoEntry>& Entries() const { return entries_; }
  const DemoEntry& Entry(const std::string& name) const;
  std::size_t size() const { return entries_.size(); }
  const std::vector<InvalidDemo>& Invalid() const { return invalid_; }
  const std::vector<std::string>& Ignored() const { return ignored_; }
  const std::filesystem::path& path() const { return dir_; }

  // Loads one demonstration; observations=false reads only the bottleneck and the trajectory's
  // twists and gripper commands (neither the observations nor the frames).
  Demonstration Load(const std::string& name, bool observations = true) const;

  // Adds (or replaces) the features of the demos in `features` to the encoder's feature file,
  // rewriting it atomically; demos already in the file and not in `features` are kept.
  void WriteFeatures(const std::string& encoder, const std::string& weights_hash,
                     const FeatureSet& features);
  // Throws kNotFound naming the key and listing the available ones when absent.
  FeatureSet ReadFeatures(const std::string& encoder, const std::string& weights_hash) const;
  std::vector<std::string> FeatureKeys() const;

  // The same for the features of the demonstrations' frames (trajectory/rgb, depth), kept in
  // their own file per encoder, <buffer>/features/frames/<key>.h5, one frames [T, D] dataset
  // per demo, and approach [A, D] beside it for a demo with an approach (its rows in the set
  // are tagged row_approach; they must be all A of the demo's approach steps).
  void WriteFrameFeatures(const std::string& encoder, const std::string& weights_hash,
                          const FrameFeatureSet& features);
  FrameFeatureSet ReadFrameFeatures(const std::string& encoder,
                                    const std::string& weights_hash) const;
  std::vector<std::string> FrameFeatureKeys() const;

 private:
  explicit MemoryBuffer(std::filesystem::path dir) : dir_(std::move(dir)) {}
  void Reload(const OpenOptions& options);
  void AdoptListed(const std::vector<DemoEntry>& listed, const std::string& written);

  std::filesystem::path dir_;
  std::vector<DemoEntry> entries_;
  std::vector<InvalidDemo> invalid_;
  std::vector<std::string> ignored_;
};

}  // namespace rarbot
