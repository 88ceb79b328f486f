// Key strings of the memory buffer on disk, mirrored from python/rarbot/constants.py (the
// source of truth; tests/python/test_buffer_schema.py checks that every value here matches).
// Layout: one directory per buffer, one HDF5 file per demonstration, a JSON manifest, and
// features/<encoder>@<hash12>.h5 files beside them.
#pragma once

#include <string_view>

namespace rarbot::schema {

inline constexpr int kBufferSchemaVersion = 1;
inline constexpr std::string_view kBufferFormat = "rarbot.buffer";
inline constexpr std::string_view kDemoFormat = "rarbot.demo";
inline constexpr std::string_view kManifestName = "manifest.json";
inline constexpr std::string_view kDemoNamePrefix = "demo_";  // DEMO_NAME_FORMAT "demo_{:05d}"
inline constexpr int kDemoNameDigits = 5;
inline constexpr std::string_view kDemoSuffix = ".h5";
inline constexpr std::string_view kFeaturesDir = "features";
// <buffer>/staging/<object>/: a collection in progress (chunks, resumable), not part of the
// memory until `rarbot collect` replaces the taught demonstration with it.
inline constexpr std::string_view kStagingDir = "staging";

// root attributes of a demonstration file
inline constexpr std::string_view kAttrFormat = "format";
inline constexpr std::string_view kAttrSchemaVersion = "schema_version";
inline constexpr std::string_view kAttrObjectId = "object_id";
inline constexpr std::string_view kAttrObjectClass = "object_class";
inline constexpr std::string_view kAttrTask = "task";
inline constexpr std::string_view kAttrSplit = "split";
inline constexpr std::string_view kAttrImageHeight = "image_height";
inline constexpr std::string_view kAttrImageWidth = "image_width";
inline constexpr std::string_view kAttrAttributesJson = "attributes_json";
// Keys inside attributes_json that the simulator's collection writes and alignment reads.
inline constexpr std::string_view kAttrsPlacement = "placement";  // object x, y, yaw at collection
inline constexpr std::string_view kAttrsRotationalSymmetry = "rotational_symmetry";  // ObjectSpec
// [x, y, z] of the wrist camera in the end-effector's yaw frame (m); the camera looks straight down
inline constexpr std::string_view kAttrsWristCameraInYawFrame = "wrist_camera_in_yaw_frame";
// The procedural catalog's seed of the object (ObjectSpec::catalog_seed; absent for a user
// object): deployment on the catalog refuses another --catalog-seed.
inline constexpr std::string_view kAttrsCatalogSeed = "catalog_seed";
// Which of an object's placements the demonstration was collected at (rarbot collect
// --demos-per-object N: 0 .. N-1; 0 is the placement of --seed itself).
inline constexpr std::string_view kAttrsPlacementIndex = "placement_index";
// The gripper's state at the bottleneck, as the robot sensed it when the demonstration was
// recorded (Robot::gripper_state): whether it held something, and the fingers' distance (m).
// Retrieval by robot state compares them with the live state (servo_loop.h, StateFilter).
inline constexpr std::string_view kAttrsStartHolding = "start_holding";
inline constexpr std::string_view kAttrsStartGripperWidth = "start_gripper_width_m";

// groups and datasets of a demonstration file
inline constexpr std::string_view kBottleneck = "bottleneck";
inline constexpr std::string_view kBottleneckPose = "bottleneck/pose";    // f64 [4]
inline constexpr std::string_view kBottleneckRgb = "bottleneck/rgb";      // u8 [H, W, 3]
inline constexpr std::string_view kBottleneckDepth = "bottleneck/depth";  // f32 [H, W]
inline constexpr std::string_view kObs = "observations";
inline constexpr std::string_view kObsRgb = "observations/rgb";      // u8 [I, H, W, 3]
inline constexpr std::string_view kObsDepth = "observations/depth";  // f32 [I, H, W]
inline constexpr std::string_view kObsPose = "observations/pose";    // f64 [I, 4]
inline constexpr std::string_view kObsLabel = "observations/label";  // f64 [I, 4]
inline constexpr std::string_view kTraj = "trajectory";
inline constexpr std::string_view kTrajTwist = "trajectory/twist";      // f64 [T, 6]
inline constexpr std::string_view kTrajGripper = "trajectory/gripper";  // f64 [T]
// Optional (both or neither): the wrist observation before each step's twist, the frames the
// baselines BC and VINN learn from. Files written before they existed have neither.
inline constexpr std::string_view kTrajRgb = "trajectory/rgb";      // u8 [T, H, W, 3]
inline constexpr std::string_view kTrajDepth = "trajectory/depth";  // f32 [T, H, W]
inline constexpr std::string_view kAttrTrajDt = "dt";
// Optional (all four or none, and only beside the trajectory's frames): the approach from the
// episode's start pose to b^W, recorded before the trajectory at its dt (A steps).
inline constexpr std::string_view kApproach = "approach";
inline constexpr std::string_view kApproachTwist = "approach/twist";      // f64 [A, 6]
inline constexpr std::string_view kApproachGripper = "approach/gripper";  // f64 [A]
inline constexpr std::string_view kApproachRgb = "approach/rgb";          // u8 [A, H, W, 3]
inline constexpr std::string_view kApproachDepth = "approach/depth";      // f32 [A, H, W]

// feature files
inline constexpr std::string_view kFeatAttrEncoder = "encoder";
inline constexpr std::string_view kFeatAttrWeightsHash = "weights_hash";
inline constexpr std::string_view kFeatAttrDim = "dim";
inline constexpr std::string_view kFeatObs = "obs";                // f32 [I, D]
inline constexpr std::string_view kFeatBottleneck = "bottleneck";  // f32 [D]
// Features of the demonstrations' frames: <buffer>/features/frames/<key>.h5, a group per demo
// holding frames f32 [T, D] (one row per trajectory step), the same root attributes.
inline constexpr std::string_view kFrameFeaturesDir = "frames";  // under kFeaturesDir
inline constexpr std::string_view kFeatFrames = "frames";        // f32 [T, D]
// beside it, when the demo has an approach: its frames' features, f32 [A, D]
inline constexpr std::string_view kFeatApproach = "approach";
inline constexpr std::string_view kFeatFormat = "rarbot.features";
inline constexpr std::string_view kFeatKeySeparator = "@";
inline constexpr int kFeatHashPrefixLen = 12;

// manifest.json
inline constexpr std::string_view kManifestFormat = "format";
inline constexpr std::string_view kManifestSchemaVersion = "schema_version";
inline constexpr std::string_view kManifestDemos = "demos";
inline constexpr std::string_view kEntryName = "name";
inline constexpr std::string_view kEntryFile = "file";
inline constexpr std::string_view kEntryObjectId = "object_id";
inline constexpr std::string_view kEntryObjectClass = "object_class";
inline constexpr std::string_view kEntryTask = "task";
inline constexpr std::string_view kEntrySplit = "split";
inline constexpr std::string_view kEntryNumObservations = "num_observations";
inline constexpr std::string_view kEntryImageHeight = "image_height";
inline constexpr std::string_view kEntryImageWidth = "image_width";
inline constexpr std::string_view kEntrySha256 = "sha256";
inline constexpr std::string_view kBufferLockName = ".lock";
inline constexpr std::string_view kBufferTmpPrefix = ".tmp-";

inline constexpr std::string_view kSplits[] = {"train", "intra", "inter"};
inline constexpr std::string_view kTasks[] = {"grasp", "pour", "close_bottle", "insert_bread",
                                              "unscrew"};

}  // namespace rarbot::schema
