"""rarbot.weights: the official encoder weight files (registry with URLs and published sha256),
their download (`rarbot weights fetch NAME`), the digest checks at download and at every load
(lock: published digests, else the digest recorded at first download or use in
weights.lock.json) and loaders for each official checkpoint format."""
