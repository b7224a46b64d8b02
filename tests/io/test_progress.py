"""The command line's progress bar (ffmip.io.progress, tqdm)."""

import io as stdio

from ffmip.io import progress_bar


def test_progress_bar_counts_and_names_steps():
    out = stdio.StringIO()
    with progress_bar(2, file=out) as bar:
        bar.set_description_str("frame 1: footprints", refresh=False)
        bar.update(1)
        bar.set_description_str("frame 1: ffm", refresh=False)
        bar.update(1)
    text = out.getvalue()
    assert "2/2" in text and "frame 1: ffm" in text and bar.n == bar.total == 2


def test_quiet_progress_bar_writes_nothing():
    out = stdio.StringIO()
    with progress_bar(3, enabled=False, file=out) as bar:
        bar.update(3)
    assert out.getvalue() == ""
