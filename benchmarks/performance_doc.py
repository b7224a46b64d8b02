"""Writes docs/performance.md from one run of the benchmarks.

Runs, each in a child process of this interpreter: the report
(``python -m ffmip report``, into docs/report beside the doc: speed against
error of every mode and peer, and every claim and target), threads.py (two threads against one), huge_pages.py (MIP levels
on huge pages or not), prefetch.py (the texel prefetch policies), filter_modes.py --against 990891f and
instruction_counts.py --against 990891f (issue 16's kernels against the build
before them; the counts need valgrind and are skipped where it is missing),
footprints_blender.py (with its bakes --against 990891f) and farm_overhead.py
(where bpy imports). Their markdown output
goes into the doc under a header naming the commit, the machine, its load and
the date, so every figure in the doc comes from the same run and none is
written by hand.

    python benchmarks/performance_doc.py [--out docs/performance.md] [--quick]
    ./run perfdoc [--quick]

--quick runs every benchmark on tiny inputs, once (a smoke test of the
benchmarks and of the doc's structure; its figures mean nothing), and skips
the instruction counts and the Blender layer, which take minutes at any size,
and the comparison with 990891f where that build is not installed yet (it
takes minutes to build).
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import revisions  # this folder is on sys.path when a script here runs

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# bpy logs colour management lines ("00:00.118  color_management | ...") and
# operator reports ("Info: Saved as ...") to stdout; they are not the
# benchmark's output.
BPY_LOG = re.compile(r"^(\d\d:\d\d\.\d{3}\s|Info: )")


#: The script name of the section made by the report (``python -m ffmip report``) instead of a benchmark.
REPORT = "report"
#: The report's sections the doc embeds, by title.
REPORT_EMBEDS = ("Summary", "Targets and the paper's claims")


@dataclass(frozen=True)
class Section:
    title: str
    script: str
    args: tuple[str, ...]  # the full run
    quick_args: tuple[str, ...] | None  # None: not run with --quick
    intro: str
    needs: str = ""  # "valgrind", "bpy", "linux", "2 cores" or "build REV" (not built by --quick)
    parts: tuple[Section, ...] = ()  # further runs in this section, each under its own title


#: The commit issue 16's kernels are measured against (its targets name it too).
ISSUE_16_BASE = "990891f"
#: The commit whose scalar kernels issue 16's replace: the bits they must keep
#: (990891f's differ by issue 19's labelling and EWA changes: same_bits.py).
ISSUE_16_BITS = "05fe3b6"


SECTIONS = [
    Section(
        "Accuracy and speed of every mode", REPORT,
        (), ("--quick", "--scenes", "checkerboard,synthetic:aniso_16"),
        "From the report's run (`python -m ffmip report`, ffmip.report): every mode and peer on every scene of "
        "`ffmip.blender.scenes.BUILDERS` at 600x600 and on the standard footprint sets, RMSE, PSNR, max error "
        "and ꟻLIP against `reference`, ns/pixel on one thread and on all, texels per pixel, table memory and a "
        "bake's seconds per frame. Below are its summary, its speed-against-error plot over all scenes and its "
        "targets; the whole report, with every plot and table, is linked first.",
        needs="bpy"),
    Section(
        "Two threads against one", "threads.py",
        (), ("--footprints", "200", "--repeats", "1", "--size", "64", "--plane", "48", "--call-sizes", "64,256"),
        "Calls alternate between one and two threads; the worker threads either poll for the next "
        "call between calls (the default, `ffmip.worker_spin()`) or sleep at once "
        "(`set_worker_spin(0)`). A CPU-time ratio near 1 means two threads do one thread's work; the "
        "last column is the machine's own ceiling for the same calls: two processes making them at once, "
        "one thread each, against one process alone. The second table shows what a call pays for its "
        "second thread beyond the work they share.",
        needs="2 cores"),
    Section(
        "MIP levels on huge pages", "huge_pages.py",
        (), ("--size", "512", "--footprints", "100", "--repeats", "1", "--rounds", "1"),
        "The same calls in child processes with transparent huge pages allowed and switched off "
        "(prctl), on a large random RGBA float texture; below 1, huge pages are faster.",
        needs="linux"),
    Section(
        "Texel prefetches", "prefetch.py",
        ("--scenes", "map,tunnel,grazing_89,camera_animation"),
        ("--footprints", "200", "--repeats", "1", "--size", "64", "--plane", "48"),
        "Each mode under each of the block loop's prefetch policies (docs/decisions.md, \"Texel prefetches\"), "
        "call by call, each call with the texture out of the caches; below 1, asking for the texels ahead "
        "paid. The default asks only for scattered blocks. The report's scenes are an image's pixels in order, "
        "as a bake filters them."),
    Section(
        "Data-parallel kernels (issue 16)", "filter_modes.py",
        ("--against", ISSUE_16_BASE, "--repeats", "4"),
        ("--against", ISSUE_16_BASE, "--repeats", "2", "--footprints", "200", "--size", "64", "--plane", "48"),
        f"This build beside the build of {ISSUE_16_BASE} (issue 16's reference revision), installed apart "
        "(benchmarks/revisions.py) and run in worker processes on the same footprints, each call on "
        "both builds in turn; the targets are issue 16's (targets.toml, "
        f"`revision = \"{ISSUE_16_BASE}\"`).",
        needs=f"build {ISSUE_16_BASE}",
        parts=(Section(
            "Instructions per pixel, before and after", "instruction_counts.py",
            ("--against", ISSUE_16_BASE), None,
            "valgrind's callgrind counts, which repeat exactly for the same build whatever the machine's "
            "load: grazing-plane footprints on a 256² checkerboard, taken evenly across the plane, "
            f"with {ISSUE_16_BASE}'s build and with this one.",
            needs="valgrind"),
            Section(
                "Same bits under every instruction set", "same_bits.py",
                ("isas", "--against", ISSUE_16_BITS), None,
                f"Every mode's outputs under each kernel copy this CPU runs, against those of {ISSUE_16_BITS}'s "
                "build (the scalar kernels the copies replace): every array must match to the bit.",
                needs=f"build {ISSUE_16_BITS}"),
        )),
    Section(
        "The Blender layer", "footprints_blender.py",
        ("--repeat", "5"), None,
        "`ffmip.blender.footprints()` on a large mesh, and the demo's bake (every mode, files "
        "written), with the bpy module.",
        needs="bpy",
        parts=(Section(
            "The bakes before and after issue 16's kernels", "footprints_blender.py",
            ("--against", ISSUE_16_BASE, "--repeat", "2"), None,
            f"The demo's 600x600 bake of every mode and a 1920x1080 bake of the same scene in four modes, "
            f"each in child processes with this build and with {ISSUE_16_BASE}'s, in turns.",
            needs=f"build {ISSUE_16_BASE}"),)),
    Section(
        "Farm chunks", "farm_overhead.py",
        ("--repeats", "3"), ("--size", "24", "--frames", "4", "--chunks", "2", "--repeats", "1"),
        "A 48-frame bake of four modes (trilinear, ffm, ffm_adaptive, ewa) of the animation scene, "
        "200x200, as one `python -m ffmip bake` and as the four chunks a `python -m ffmip farm "
        "--chunk 12` job runs, one after the other, each a fresh process (start-up, opening the "
        ".blend, building the pyramid, loading tables), then merged; medians of interleaved runs.",
        needs="bpy"),
]


def missing(needs: str, quick: bool) -> str | None:
    """Why a section cannot run here (with --quick if ``quick``), or None."""
    if needs.startswith("build ") and quick:
        rev = needs.split(" ", 1)[1]
        if not revisions.installed(revisions.resolve(rev)):
            return (f"the build of {rev} is not installed, and --quick builds none "
                    f"(`python benchmarks/filter_modes.py --against {rev}` installs it)")
    if needs == "valgrind" and not shutil.which("valgrind"):
        return "valgrind is not on PATH"
    if needs == "bpy" and importlib.util.find_spec("bpy") is None:
        return "bpy does not import in this interpreter"
    if needs == "linux" and not sys.platform.startswith("linux"):
        return "huge pages are requested on Linux only"
    if needs == "2 cores" and (os.cpu_count() or 1) < 2:
        return "needs at least two cores"
    return None


def run_section(section: Section, quick: bool, report: Path) -> tuple[str, float]:
    """(markdown body, seconds) of one section and its parts; the report's
    is written into folder ``report``."""
    body, seconds = run_script(section, quick, report)
    for part in section.parts:
        text, more = run_section(part, quick, report)
        body += f"\n### {part.title}\n\n{part.intro}\n\n{text}"
        seconds += more
    return body, seconds


def run_script(section: Section, quick: bool, report: Path) -> tuple[str, float]:
    """(markdown body, seconds) of one section's own run."""
    args = section.quick_args if quick else section.args
    if args is None:
        return "Not run with `--quick`.\n", 0.0
    why = missing(section.needs, quick)
    if why:
        return f"Not run: {why}.\n", 0.0
    if section.script == REPORT:
        args = (*args, "--out", str(report))
        argv = ["-m", "ffmip", "report", *args]
    else:
        argv = [str(HERE / section.script), *args]
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, *argv], capture_output=True, text=True,
                         cwd=ROOT, env={**os.environ, "PYTHONHASHSEED": "0"})
    seconds = time.perf_counter() - t0
    if run.returncode != 0:
        raise RuntimeError(f"{section.script} {' '.join(args)} failed ({run.returncode}):\n{run.stderr[-3000:]}")
    if section.script == REPORT:
        return report_body(report, args, seconds), seconds
    lines = []
    for line in run.stdout.splitlines():
        if BPY_LOG.match(line):
            continue
        # The script's title sits below the section's heading, its own
        # sections below that.
        heading = re.match(r"^(#+) ", line)
        lines.append("#" * min(len(heading.group(1)) + 2, 4) + line[heading.end() - 1:] if heading else line)
    body = "\n".join(lines).strip() + "\n"
    command = " ".join(["python", f"benchmarks/{section.script}", *args])
    return f"`{command}` ({seconds:.0f} s)\n\n{body}", seconds


def report_body(report: Path, args: tuple[str, ...], seconds: float) -> str:
    """The report section: a link to the report, its summary plot, and its
    REPORT_EMBEDS sections, headings and links made relative to the doc."""
    link = report.name  # the report folder sits beside the doc
    text = (report / "index.md").read_text()
    parts = dict(re.findall(r"^## (.+?)\n(.*?)(?=^## |\Z)", text, re.M | re.S))
    where = os.path.relpath(report, ROOT)
    shown = args[:-2] + ("--out", str(report) if where.startswith("..") else where)
    lines = [f"`python -m ffmip report {' '.join(shown)}` ({seconds:.0f} s): the whole report is "
             f"[{link}/index.md]({link}/index.md).", ""]
    if (report / "figures" / "speed-error-summary.png").is_file():
        lines += [f"![speed against error, all scenes]({link}/figures/speed-error-summary.png)", ""]
    for title in REPORT_EMBEDS:
        body = re.sub(r"^(#+) ", lambda m: "#" * min(len(m.group(1)) + 1, 4) + " ", parts[title].strip(), flags=re.M)
        body = re.sub(r"\]\((figures|data)/", rf"]({link}/\1/", body)
        lines += [f"### {title}", "", body, ""]
    return "\n".join(lines)


def git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=ROOT, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def machine() -> str:
    """CPU model, hardware threads, memory, OS and interpreter, in one line."""
    cpu = platform.processor() or platform.machine()
    try:
        info = Path("/proc/cpuinfo").read_text()
        cpu = re.search(r"^model name\s*:\s*(.+)$", info, re.M).group(1).strip()
    except (OSError, AttributeError):
        pass
    memory = ""
    try:
        kib = int(re.search(r"^MemTotal:\s*(\d+)", Path("/proc/meminfo").read_text(), re.M).group(1))
        memory = f", {kib / 2**20:.0f} GiB memory"
    except (OSError, AttributeError):
        pass
    import numpy

    return (f"{cpu}, {os.cpu_count()} hardware threads{memory}; {platform.system()} {platform.release()}; "
            f"Python {platform.python_version()}, numpy {numpy.__version__}")


def load() -> str:
    try:
        return " / ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def document(quick: bool, report: Path) -> str:
    """The whole doc, running every section (the report into folder ``report``)."""
    import ffmip

    started = datetime.datetime.now(datetime.timezone.utc)
    commit = git("rev-parse", "--short=12", "HEAD") or "unknown"
    # The doc itself is the one file a run changes; any other change means the
    # figures belong to no commit.
    dirty = [line for line in git("status", "--porcelain", "--untracked-files=no").splitlines()
             if not line.endswith("docs/performance.md") and "docs/report/" not in line]
    load_start = load()
    bodies = []
    total = 0.0
    for section in SECTIONS:
        body, seconds = run_section(section, quick, report)
        total += seconds
        bodies.append(f"## {section.title}\n\n{section.intro}\n\n{body}")
    command = "./run perfdoc" + (" --quick" if quick else "")
    head = [
        "# Performance",
        "",
        f"Generated by `{command}` (`python benchmarks/performance_doc.py`); do not edit it, run it again.",
        "Every figure below comes from that one run; ratios compare measurements of the same run.",
        "",
        f"- commit: `{commit}`" + (" with uncommitted changes" if dirty else "") + f", ffmip {ffmip.__version__}",
        f"- machine: {machine()}",
        f"- load average (1 / 5 / 15 min): {load_start} at the start, {load()} at the end",
        f"- run: {started:%Y-%m-%d %H:%M} UTC, {total / 60:.1f} min of benchmarks"
        + (" (`--quick`: tiny inputs, figures meaningless)" if quick else ""),
        "",
        "Sections: " + ", ".join(f"[{s.title}](#{anchor(s.title)})" for s in SECTIONS) + ".",
        "",
    ]
    return "\n".join(head) + "\n" + "\n".join(bodies)


def anchor(title: str) -> str:
    """GitHub's anchor of a heading."""
    return re.sub(r"[^a-z0-9 -]", "", title.lower()).replace(" ", "-")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"), help="the file to write")
    ap.add_argument("--quick", action="store_true", help="tiny inputs, one run each: a smoke test")
    args = ap.parse_args()
    out = Path(args.out)
    text = document(args.quick, out.resolve().parent / "report")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(text)
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
