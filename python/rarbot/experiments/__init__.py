"""The paper's experiments (Sec. IV) as commands: `rarbot experiment NAME` (cli.py)."""
