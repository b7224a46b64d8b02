"""The command line's progress bar, through tqdm: on stderr, one bar that
redraws in place on a terminal (tqdm's own choice of how to behave
elsewhere), nothing at all when disabled (``--quiet``)."""

from __future__ import annotations

from tqdm import tqdm


def progress_bar(total: int, enabled: bool = True, file=None) -> tqdm:
    """A tqdm bar of ``total`` steps on ``file`` (None: stderr); advance it
    with ``update(1)``, name the current step with ``set_description_str``,
    and ``close()`` it (or use it as a context manager)."""
    return tqdm(total=total, disable=not enabled, file=file, unit="step", dynamic_ncols=True, leave=True)
