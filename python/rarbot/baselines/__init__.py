"""The paper's baselines (Sec. IV-A) that need training: BC (rarbot train-bc: bc.py, the compact
CNN or a frozen pretrained backbone) and BC-GUAPO (rarbot train-guapo: guapo.py, the aligner
without a goal + a last-inch BC policy). VINN needs none and runs in the C++ runtime
(rarbot-deploy --method vinn); see docs/baselines.md."""
