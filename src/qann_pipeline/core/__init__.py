"""The layer every other package stands on: process lifetimes and locks (more of the core, config,
paths, seeds, io and errors, moves here with the packages-by-phase layout)."""
