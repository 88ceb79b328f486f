"""rarbot.testing: helpers for tests and benchmarks, never imported by library code.

They build small, valid inputs without a simulator, a robot or downloaded weights:

- align_scenes: a learnable toy alignment scene (a blob and a bar drawn where the displacement
  d^E puts the object) and buffers of it (`alignment_demonstration`, `write_alignment_buffer`)
- retrieval_scenes: RGB-D views of simple object classes, as buffers on which retrieval is
  learnable from colour and shape (`object_class_demonstration`, `make_retrieval_pair`)
- random_demos: random but valid demonstrations (`random_demonstration`) and a byte-equality
  check (`assert_demos_equal`) for the buffer's round trips
- parity_fixtures: `python -m rarbot.testing.parity_fixtures OUT_DIR` writes the TorchScript
  models, inputs and Python outputs that the C++ parity tests (tests/cpp/models) compare with
- standin_models: TorchScript stand-ins with manifests (random-weight ResNet-18 encoder and
  aligner, `write_model` for analytic test models)

Only tests, tests/cpp's generators and rarbot.bench import this package;
tests/python/test_testing_boundary.py fails if any other module under rarbot/ does.
"""
