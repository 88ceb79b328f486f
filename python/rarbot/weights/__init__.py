"""rarbot.weights: the official encoder weight files (registry with URLs and sha256), their
download (`rarbot weights fetch NAME`) and loaders for each official checkpoint format."""
