"""The benchmark's gallery (issue 9): the worst runs per arm re-simulated (deterministic) and
drawn as a PNG and an animated GIF each, on the local pool whatever the executor. The drawing
is in `blfmpc.analysis.benchmark_figures`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from blfmpc.analysis.benchmark_figures import draw_case, small_gif_writer, worst_cases
from blfmpc.pipeline.benchmark.plan import Plan
from blfmpc.pipeline.benchmark.store import scenario_of


@dataclass(frozen=True)
class GalleryJob:
    """One gallery case (a picklable job): the arm on the scenario, drawn to ``base``.png/.gif."""

    cfg: dict
    arm: dict
    defaults: dict
    scenario: dict
    base: str
    frames: int
    dpi: int


def gallery_case(job: GalleryJob) -> tuple[list[str], str]:
    """Re-simulate one case (deterministic), draw it over the physical obstacles (models dashed)
    as a PNG and animate it as a GIF through matplotlib's Pillow writer: the still parts drawn
    once, each frame the path, its end marker and the title (the time) drawn over them
    (blitting, `_canvas_writer`). Returns (paths written, the run's status)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from blfmpc.pipeline.bench_run import BenchParams, run_metrics_world, simulate_one
    from blfmpc.pipeline.io import atomic_write_bytes, save_figure

    params = BenchParams.for_arm(job.cfg, job.arm, job.defaults)
    scen, name = job.scenario, job.arm["name"]
    res, models = simulate_one(scen, job.arm, params)
    m = run_metrics_world(res, scen, params)
    title = f"{name} on {scen['id']}: {m['status']}, final distance {m['final_distance']:.2f} m"
    fig, ax = plt.subplots(figsize=(4.2, 4.2))
    draw_case(ax, scen, res, models, title)
    ax.legend(fontsize=6, loc="best")
    base = Path(job.base)
    written = save_figure(fig, base, formats=("png",), dpi=100)
    plt.close(fig)
    n = len(res.data["x"])
    frames = np.unique(np.linspace(1, n, job.frames).astype(int))
    fig, ax = plt.subplots(figsize=(3.2, 3.2), dpi=job.dpi)   # the canvas at the GIF's dpi: it is the frame
    line, dot = draw_case(ax, scen, res, models, "")
    x, y, t = res.data["x"], res.data["y"], res.data["t"]
    ax.set_title(f"{name} / {scen['id']}  t = {t[0]:.1f} s", fontsize=7)
    moving = (line, dot, ax.title)
    for a in moving:   # left out of the full draw, drawn per frame over the still background
        a.set_animated(True)
    tmp = base.with_name(f".{base.name}.part.gif")
    writer = _canvas_writer(small_gif_writer(8))
    try:
        with writer.saving(fig, str(tmp), job.dpi):
            fig.canvas.draw()                          # obstacles, models, axes, labels: once
            still = fig.canvas.copy_from_bbox(fig.bbox)
            for k in frames.tolist():
                fig.canvas.restore_region(still)
                line.set_data(x[:k], y[:k])
                dot.set_data(x[k - 1:k], y[k - 1:k])
                ax.title.set_text(f"{name} / {scen['id']}  t = {t[k - 1]:.1f} s")
                for a in moving:
                    ax.draw_artist(a)
                writer.grab_frame()
        atomic_write_bytes(base.with_suffix(".gif"), tmp.read_bytes())
    finally:   # interrupted: no partial frames left behind (the visible GIF is written atomically)
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return written + [str(base.with_suffix(".gif"))], m["status"]


def _canvas_writer(writer):
    """``writer`` (matplotlib's PillowWriter or a subclass) taking each frame from the canvas as
    it stands instead of a full redraw per frame (PillowWriter.grab_frame saves the whole figure
    again): the caller restores the still background and draws the moving artists on it
    (matplotlib's blitting), the same image for a fraction of the rendering."""
    from PIL import Image

    class CanvasFrames(type(writer)):
        def grab_frame(self, **savefig_kwargs):   # noqa: ARG002 - the canvas is already drawn
            canvas = self.fig.canvas
            im = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
            # as PillowWriter.grab_frame: RGB unless the frame has transparency (copied: the buffer is reused)
            self._frames.append(im.convert("RGB") if im.getextrema()[3][0] == 255 else im.copy())

    writer.__class__ = CanvasFrames
    return writer


def gallery(plan: Plan, df, out: Path, log) -> list[str]:
    """The worst cases per arm (`worst_cases`), each drawn and animated by
    `gallery_case`, on the local pool (``benchmark.workers``) whatever the executor."""
    from joblib import Parallel, delayed

    spec = plan.spec
    arms = {a["name"]: a for a in spec.arms}
    by_id: dict = {}
    jobs = []
    for stale in (out / "gallery").glob(".*.part.gif"):   # left by a worker killed mid-write
        stale.unlink(missing_ok=True)
    for arm_name, sid in worst_cases(df, spec.gallery["per_arm"]):
        row = df[(df["arm"] == arm_name) & (df["scenario"] == sid)].iloc[0]
        scen = by_id.setdefault(sid, scenario_of(plan, int(row["index"])))
        jobs.append(GalleryJob(plan.cfg, arms[arm_name], plan.defaults, scen,
                               str(out / "gallery" / f"{arm_name}__{sid}"), spec.gallery["frames"], spec.gallery["dpi"]))
    if spec.workers > 1 and len(jobs) > 1:
        results = Parallel(n_jobs=min(spec.workers, len(jobs)), return_as="generator")(
            delayed(gallery_case)(j) for j in jobs)
    else:
        results = (gallery_case(j) for j in jobs)
    written = []
    for job, (paths, status) in zip(jobs, results):
        written += paths
        log(f"gallery {Path(job.base).name}: {status}")
    return written
