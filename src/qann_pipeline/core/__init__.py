"""The layer every other package stands on: the config rules (config.py), the arms' overlays
(arms.py), where every file lives (paths.py), the training seeds and the per-seed workers
(seeds.py), atomic writes (io.py), user-facing errors (errors.py), determinism (reproducible.py),
progress output, process lifetimes, locks and bounded zip reads."""
