"""Progress bars for long work (tqdm on stderr), or none."""

from __future__ import annotations


def progress_bar(enabled: bool, **kwargs):
    """A tqdm bar refreshed at most once a second, or None when ``enabled`` is false."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(mininterval=1.0, **kwargs)
