"""Key strings and defaults, defined once. C++ mirrors the buffer's keys in
cpp/include/rarbot/buffer_schema.h. Defaults of the C++ runtime and simulator are not copied
here: Python reads them from default-constructed bound structs (rarbot._core.AlignConfig(),
SafetyLimits(), IndexConfig(), RuntimeConfig(), WorldConfig(), SimRobotConfig(), VideoConfig())."""

# ---- memory buffer: one directory, one HDF5 file per demonstration, a JSON manifest ----
BUFFER_SCHEMA_VERSION = 1
BUFFER_FORMAT = "rarbot.buffer"
DEMO_FORMAT = "rarbot.demo"
MANIFEST_NAME = "manifest.json"
DEMO_NAME_FORMAT = "demo_{:05d}"  # zero-padded, robomimic style
DEMO_SUFFIX = ".h5"
FEATURES_DIR = "features"  # <buffer>/features/<encoder>@<hash12>.h5, one file per encoder
STAGING_DIR = "staging"  # <buffer>/staging/<object>/: a collection in progress (resumable)

# root attributes of a demonstration file
ATTR_FORMAT = "format"
ATTR_SCHEMA_VERSION = "schema_version"
ATTR_OBJECT_ID = "object_id"
ATTR_OBJECT_CLASS = "object_class"
ATTR_TASK = "task"
ATTR_SPLIT = "split"
ATTR_IMAGE_HEIGHT = "image_height"
ATTR_IMAGE_WIDTH = "image_width"
ATTR_ATTRIBUTES_JSON = "attributes_json"  # free-form attributes, JSON text
# keys inside attributes_json that the simulator's collection writes and alignment reads
ATTRS_PLACEMENT = "placement"  # [x, y, yaw] of the object at collection (world)
ATTRS_ROTATIONAL_SYMMETRY = "rotational_symmetry"  # 1 none, n n-fold, 0 continuous (ObjectSpec)
# [x, y, z] of the wrist camera in the end-effector's yaw frame (m); the camera looks straight down
ATTRS_WRIST_CAMERA_IN_YAW_FRAME = "wrist_camera_in_yaw_frame"
# the procedural catalog's seed of the object (absent for a user object); deployment on the
# catalog refuses another --catalog-seed (the same name is another object under another seed)
ATTRS_CATALOG_SEED = "catalog_seed"
# The gripper at the bottleneck as the robot sensed it (Robot.gripper_state): holding, width (m)
ATTRS_START_HOLDING = "start_holding"
ATTRS_START_GRIPPER_WIDTH = "start_gripper_width_m"
# --retrieval-state (servo_loop.h StateFilter): retrieve among the demonstrations that started in
# the robot's gripper state; the C++ runtime's default is the last
RETRIEVAL_STATES = ("off", "holding", "holding-width")
FOLLOW_HEIGHT_HELP = (
    "after the alignment's stop, move along z by the bottleneck view's object top minus the live "
    "view's (depth): the replay starts as far above the live object as the demonstration did "
    "above its own (AlignConfig.height; on by default)"
)
RETRIEVAL_STATE_HELP = (
    "retrieve among the demonstrations that started in the robot's gripper state: holding / "
    "empty (holding), also the fingers' width (holding-width, the default), or by image alone "
    "as the paper (off)"
)
# which of an object's placements the demo was collected at (rarbot collect --demos-per-object
# N: 0 .. N-1; 0 is the placement of --seed itself)
ATTRS_PLACEMENT_INDEX = "placement_index"

# groups and datasets of a demonstration file
BOTTLENECK = "bottleneck"
BOTTLENECK_POSE = "bottleneck/pose"  # float64 [4]   b^W (x, y, z, theta)
BOTTLENECK_RGB = "bottleneck/rgb"  # uint8 [H, W, 3]
BOTTLENECK_DEPTH = "bottleneck/depth"  # float32 [H, W] metres
OBS = "observations"
OBS_RGB = "observations/rgb"  # uint8 [I, H, W, 3]
OBS_DEPTH = "observations/depth"  # float32 [I, H, W]
OBS_POSE = "observations/pose"  # float64 [I, 4]   p_i^W
OBS_LABEL = "observations/label"  # float64 [I, 4]   d^E_i (yaw frame of p_i)
TRAJ = "trajectory"
TRAJ_TWIST = "trajectory/twist"  # float64 [T, 6]   (v, w) in the end-effector frame
TRAJ_GRIPPER = "trajectory/gripper"  # float64 [T]      gripper command in [0, 1]
# Optional (both or neither): the wrist observation before each step's twist, the frames the
# baselines BC and VINN learn from. Files written before they existed have neither.
TRAJ_RGB = "trajectory/rgb"  # uint8 [T, H, W, 3]
TRAJ_DEPTH = "trajectory/depth"  # float32 [T, H, W]
ATTR_TRAJ_DT = "dt"  # attribute of the trajectory group, seconds
# Optional (all four or none, and only beside the trajectory's frames): the approach from the
# episode's start pose to b^W, recorded before the trajectory at its dt (A steps).
APPROACH = "approach"
APPROACH_TWIST = "approach/twist"  # float64 [A, 6]
APPROACH_GRIPPER = "approach/gripper"  # float64 [A]
APPROACH_RGB = "approach/rgb"  # uint8 [A, H, W, 3]
APPROACH_DEPTH = "approach/depth"  # float32 [A, H, W]

# feature files
FEAT_ATTR_ENCODER = "encoder"
FEAT_ATTR_WEIGHTS_HASH = "weights_hash"
FEAT_ATTR_DIM = "dim"
FEAT_OBS = "obs"  # float32 [I, D] per demo group
FEAT_BOTTLENECK = "bottleneck"  # float32 [D]
# Features of the demonstrations' frames: <buffer>/features/frames/<key>.h5, a group per demo
# holding frames float32 [T, D] (one row per trajectory step), the same root attributes.
FRAME_FEATURES_DIR = "frames"  # under FEATURES_DIR
FEAT_FRAMES = "frames"  # float32 [T, D]
FEAT_APPROACH = "approach"  # float32 [A, D] beside it, when the demo has an approach
FEAT_FORMAT = "rarbot.features"
FEAT_KEY_SEPARATOR = "@"  # features/<encoder>@<weights_hash[:12]>.h5
FEAT_HASH_PREFIX_LEN = 12

# manifest.json: {"format", "schema_version", "demos": [entry, ...]}
MANIFEST_FORMAT = "format"
MANIFEST_SCHEMA_VERSION = "schema_version"
MANIFEST_DEMOS = "demos"
ENTRY_NAME = "name"
ENTRY_FILE = "file"
ENTRY_OBJECT_ID = "object_id"
ENTRY_OBJECT_CLASS = "object_class"
ENTRY_TASK = "task"
ENTRY_SPLIT = "split"
ENTRY_NUM_OBSERVATIONS = "num_observations"
ENTRY_IMAGE_HEIGHT = "image_height"
ENTRY_IMAGE_WIDTH = "image_width"
ENTRY_SHA256 = "sha256"
BUFFER_LOCK_NAME = ".lock"  # flock'ed by appenders (C++ and Python)
BUFFER_TMP_PREFIX = ".tmp-"  # temporary files, renamed into place; ignored on open

SPLITS = ("train", "intra", "inter")
TASKS = ("grasp", "pour", "close_bottle", "insert_bread", "unscrew")

# ---- images ----
IMAGE_SIZE = 128  # the models' input size (the simulator's camera: WorldConfig().wrist_camera)

# ---- control ----
CONTROL_RATE_HZ = 20.0

# ---- model artefacts (models/<name>/manifest.json) ----
MODEL_MANIFEST_NAME = "manifest.json"
MODEL_ARTIFACT_NAME = "model.ts"
MODEL_KIND_ALIGNMENT = "alignment"
MODEL_KIND_ENCODER = "encoder"
MODEL_KIND_POLICY = "policy"  # a closed-loop baseline (BC): rgb, depth -> twist, gripper

# ---- retrieval encoders and their weights (owner: retrieval) ----
WEIGHTS_DIR_ENV = "RARBOT_WEIGHTS_DIR"  # where official weight files live
WEIGHTS_DEFAULT_DIR = "~/.cache/rarbot/weights"
WEIGHTS_OFFICIAL = "official"  # --weights value meaning "the registry's official file"
ENCODER_CHECKPOINT_NAME = "encoder.pt"  # trained rarbot encoders: models/enc_<name>/encoder.pt
ENCODER_CKPT_FORMAT = "rarbot.encoder_checkpoint"

# ---- deployment runtime and evaluation (owner: runtime) ----
EPISODE_RECORD_FORMAT = (
    "rarbot.episode"  # one JSON line per episode (cpp/include/rarbot/runtime/episode_record.h)
)
RESULTS_FORMAT = "rarbot.results"
SPLIT_ALL = "all"
EVAL_METHOD_RAR = "rar"  # retrieval, alignment, replay (the paper's method)
EVAL_METHOD_VINN = "vinn"  # the baselines (paper Sec. IV-A; docs/baselines.md)
EVAL_METHOD_BC = "bc"
EVAL_METHOD_BC_GUAPO = "bc-guapo"
EVAL_METHODS = (EVAL_METHOD_RAR, EVAL_METHOD_VINN, EVAL_METHOD_BC, EVAL_METHOD_BC_GUAPO)
EVAL_GOAL_RETRIEVED = "retrieved"  # the runtime's retrieval picks the goal demo
EVAL_GOAL_ORACLE = "oracle"  # the right demo given (Runtime goal_demo; alignment in isolation)
EVAL_GOALS = (EVAL_GOAL_RETRIEVED, EVAL_GOAL_ORACLE)
EVAL_EPISODES_PER_OBJECT = 10  # the paper's protocol
EVAL_RECORDS_FILE = "episodes.jsonl"  # rarbot eval --out DIR: every episode's record
SPLIT_LABELS = {"train": "train", "intra": "intra-class", "inter": "inter-class"}

# ---- simulator (its defaults: rarbot._core.WorldConfig(), SimRobotConfig(), VideoConfig()) ----
SIM_GL_ENV = "RARBOT_GL"  # "egl" (default) or "osmesa" (read by cpp/src/sim/renderer.cc)
SIM_GL_BACKENDS = ("egl", "osmesa")

# The help of every command's --objects (one resolver: rarbot.sim.catalog.resolve_objects, and
# rarbot-deploy's C++ sim::ResolveObjects behind it).
OBJECTS_HELP = (
    "catalog object names, split:NAME / split:all, user spec .json files or directories of them "
    "(docs/objects.md), mixed"
)
