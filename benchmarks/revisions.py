"""Another revision of this repository, built and installed beside the current build.

The benchmarks that compare two builds (``filter_modes.py --against REV``,
``instruction_counts.py --against REV``) run the other build in child
processes whose PYTHONPATH starts with the folder it is installed into, so it
shadows the ffmip installed in the interpreter's own environment. The sources
are ``git archive`` of REV unpacked under ``build/against/<sha>/``, built by
pip with this interpreter's build tools (no build isolation, no downloads) and
installed with ``pip --target`` into ``.venvs/against/<sha>/``; both folders are
ignored by git. An install is keyed by REV's full sha and reused by every later
run; it is moved into place only once complete, so an interrupted build leaves
nothing that looks finished.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def git(*args: str, root: Path = ROOT) -> str:
    return subprocess.run(["git", *args], capture_output=True, text=True, cwd=root, check=True).stdout.strip()


def resolve(rev: str, root: Path = ROOT) -> str:
    """The full sha of commit ``rev`` (any name git takes); ValueError if none."""
    try:
        return git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}", root=root)
    except subprocess.CalledProcessError:
        raise ValueError(f"{rev!r} names no commit of {root}") from None


def site(sha: str, root: Path = ROOT) -> Path:
    """The folder the build of commit ``sha`` (full) is installed into."""
    return root / ".venvs" / "against" / sha


def installed(sha: str, root: Path = ROOT) -> bool:
    """Whether the build of ``sha`` is installed (and complete)."""
    return (site(sha, root) / "ffmip").is_dir()


def install(rev: str, root: Path = ROOT, python: str = sys.executable, log=sys.stderr) -> Path:
    """The folder holding the ffmip of revision ``rev``, building and
    installing it first unless an earlier run did (a few minutes)."""
    sha = resolve(rev, root)
    target = site(sha, root)
    if installed(sha, root):
        return target
    src = root / "build" / "against" / sha / "src"
    print(f"building ffmip at {sha[:12]} into {target} (once; later runs reuse it)", file=log, flush=True)
    shutil.rmtree(src, ignore_errors=True)
    src.mkdir(parents=True)
    tar = src.parent / "src.tar"
    git("archive", "--format=tar", f"--output={tar}", sha, root=root)
    subprocess.run(["tar", "-xf", str(tar), "-C", str(src)], check=True)
    tar.unlink()
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = Path(tempfile.mkdtemp(prefix=f".{sha[:12]}-", dir=target.parent))
    try:
        run = subprocess.run([python, "-m", "pip", "install", "-q", "--no-build-isolation", "--no-deps",
                              "--target", str(partial), str(src)], capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"building ffmip at {sha[:12]} failed:\n{run.stdout[-2000:]}{run.stderr[-4000:]}")
        # A concurrent run may have finished the same build first: keep its copy.
        try:
            partial.rename(target)
        except OSError:
            if not installed(sha, root):
                raise
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    return target


def child_env(site_dir: Path | None = None, isa: str | None = None) -> dict[str, str]:
    """The environment of a child process that imports the build in
    ``site_dir`` (None: the interpreter's own), under the forced ISA ``isa``
    (FFMIP_ISA; None: the build picks one for the CPU). OpenBLAS gets no
    worker threads (idle ones spin on the other core) and hashing a fixed
    seed, so children of two builds differ only in the build."""
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
    env.pop("FFMIP_ISA", None)
    if isa:
        env["FFMIP_ISA"] = isa
    if site_dir is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(site_dir), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def isa_of(env: dict[str, str]) -> str | None:
    """The kernel set (ffmip.isa()) a child process with environment ``env``
    runs, None for a build without run-time ISA dispatch; RuntimeError with
    the child's message where ffmip does not import (an ISA forced that the
    CPU cannot run)."""
    run = subprocess.run([sys.executable, "-c", "import ffmip; print(getattr(ffmip, 'isa', lambda: '')())"],
                         capture_output=True, text=True, env=env)
    if run.returncode != 0:
        raise RuntimeError(f"ffmip does not import (FFMIP_ISA={env.get('FFMIP_ISA', '')}):\n{run.stderr[-2000:]}")
    return run.stdout.strip() or None


def require_isa(env: dict[str, str], isa: str | None) -> None:
    """Exits (status 1, with the reason) unless the build of ``env`` runs
    the forced ISA ``isa`` (None: nothing forced, nothing to check)."""
    if isa is None:
        return
    try:
        runs = isa_of(env)
    except RuntimeError as e:
        sys.exit(f"--isa {isa}: {e}")
    if runs != isa:
        sys.exit(f"--isa {isa}: this build runs {runs or 'without run-time ISA dispatch (no ffmip.isa())'}")
