"""Key strings and defaults, defined once. C++ mirrors these in cpp/include/rarbot/buffer_schema.h."""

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
ATTR_TRAJ_DT = "dt"  # attribute of the trajectory group, seconds

# feature files
FEAT_ATTR_ENCODER = "encoder"
FEAT_ATTR_WEIGHTS_HASH = "weights_hash"
FEAT_ATTR_DIM = "dim"
FEAT_OBS = "obs"  # float32 [I, D] per demo group
FEAT_BOTTLENECK = "bottleneck"  # float32 [D]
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
IMAGE_SIZE = 128
DEFAULT_FOVY_DEG = 42.0

# ---- alignment / runtime ----
ALIGN_STOP_TRANSLATION_M = 5e-3  # gamma of Algorithm 2
ALIGN_GAIN = 0.7  # fraction of each predicted displacement executed (servo_loop.h)
ALIGN_MAX_STEP_M = 0.05  # per-step clipping of the translation (servo_loop.h)
ALIGN_MAX_STEP_RAD = 0.35  # per-step clipping of the rotation (servo_loop.h)
ALIGN_STOP_ROTATION_RAD = 0.0349  # 2 degrees
# stop after this many iterations in a row within ALIGN_STOP_TRANSLATION_M whatever the
# rotation (servo_loop.h: a rotation the image cannot show must not block convergence)
ALIGN_ROTATION_SETTLE_ITERATIONS = 3
CONTROL_RATE_HZ = 20.0

# ---- model artefacts (models/<name>/manifest.json) ----
MODEL_MANIFEST_NAME = "manifest.json"
MODEL_ARTIFACT_NAME = "model.ts"
MODEL_KIND_ALIGNMENT = "alignment"
MODEL_KIND_ENCODER = "encoder"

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
EVAL_METHOD_RAR = "rar"
EVAL_EPISODES_PER_OBJECT = 10  # the paper's protocol
SPLIT_LABELS = {"train": "train", "intra": "intra-class", "inter": "inter-class"}
# retrieval index of the runtime (cpp/include/rarbot/runtime/index_config.h; rarbot-deploy --index)
INDEX_EXACT = "exact"
INDEX_FAISS_HNSW = "faiss-hnsw"
INDEX_FAISS_IVF = "faiss-ivf"
INDEX_KINDS = (INDEX_EXACT, INDEX_FAISS_HNSW, INDEX_FAISS_IVF)

# ---- simulator (owner: sim core; mirrors cpp/include/rarbot/sim/world.h) ----
SIM_GL_ENV = "RARBOT_GL"  # "egl" (default) or "osmesa"
SIM_GL_BACKENDS = ("egl", "osmesa")
SIM_WRIST_CAMERA = "wrist"
SIM_THIRD_PERSON_CAMERA = "third_person"
SIM_OBJECT_BODY = "object"
SIM_HELD_BODY = "held"
SIM_START_HEIGHT_M = 0.70  # wrist camera above the table at episode start (paper Sec. IV)
SIM_PHYSICS_DT = 0.002
SIM_VIDEO_FPS = 30.0
