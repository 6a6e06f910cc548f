"""The DVC stages: one thin module each (read params.yaml, call the library, write outputs atomically)."""
