"""The paper's baselines (Sec. IV-A) that need training: BC (rarbot train-bc). VINN needs none
and runs in the C++ runtime (rarbot-deploy --method vinn); see docs/baselines.md."""
