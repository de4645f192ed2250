"""The gallery's GIF frames by blitting (issue 20's speed targets): `_canvas_writer` takes each
frame from the canvas after the still background is restored and the moving artists drawn on it;
held here to matplotlib's own PillowWriter, which redraws the whole figure per frame: the same
frames, pixel for pixel, when the moving artists overlap nothing drawn after them."""

from __future__ import annotations

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from blfmpc.pipeline.benchmark.gallery import _canvas_writer  # noqa: E402

X = np.linspace(0.0, 4.0, 50)
Y = 0.5 * X
STEPS = (1, 10, 30, 50)


def _scene(animated: bool):
    fig, ax = plt.subplots(figsize=(2.0, 2.0), dpi=50)
    ax.add_patch(Polygon([(3.0, 0.0), (4.0, 0.0), (4.0, 1.0)], fc="0.6", ec="k"))
    ax.set_xlim(-0.5, 4.5)
    ax.set_ylim(-0.5, 4.5)
    ax.set_xlabel("x (m)")
    (line,) = ax.plot([], [], color="tab:blue")
    ax.set_title("t = 0.0 s", fontsize=7)
    moving = (line, ax.title)
    for a in moving:
        a.set_animated(animated)
    return fig, ax, line, moving


def _frames(tmp_path, blit: bool) -> list[np.ndarray]:
    fig, ax, line, moving = _scene(blit)
    writer = _canvas_writer(PillowWriter(fps=4)) if blit else PillowWriter(fps=4)
    with writer.saving(fig, str(tmp_path / ("b.gif" if blit else "f.gif")), 50):
        if blit:
            fig.canvas.draw()
            still = fig.canvas.copy_from_bbox(fig.bbox)
        for k in STEPS:
            line.set_data(X[:k], Y[:k])
            ax.title.set_text(f"t = {k / 10:.1f} s")
            if blit:
                fig.canvas.restore_region(still)
                for a in moving:
                    ax.draw_artist(a)
            writer.grab_frame()
        frames = [np.asarray(f.convert("RGB")) for f in writer._frames]
    plt.close(fig)
    return frames


def test_blitted_frames_are_the_full_redraws(tmp_path):
    full, blit = _frames(tmp_path, False), _frames(tmp_path, True)
    assert len(full) == len(blit) == len(STEPS)
    assert all(a.shape == b.shape == (100, 100, 3) for a, b in zip(full, blit))
    assert all(np.array_equal(a, b) for a, b in zip(full, blit))
    assert not np.array_equal(blit[0], blit[-1])   # the path grows: the frames are not one still image


def test_gallery_case_draws_a_growing_path_over_one_still_background(tmp_path):
    """`gallery_case` itself (not a copy of its loop): the GIF has one frame per requested step,
    every frame keeps the still background drawn once (the pixels no frame changes are most of
    the image), and the moving part grows from the first frame to the last (a background restored
    after the moving artists are drawn gives frames all equal to the first: checked by hand)."""
    from PIL import Image, ImageSequence

    from blfmpc.pipeline.benchmark.gallery import GalleryJob, gallery_case
    from blfmpc.pipeline.benchmark.plan import chunk_scenarios, jobs_of, make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    plan = make_plan(compose_benchmark(["benchmark=ci", "benchmark.n_scenarios=2", f"benchmark.out_dir={tmp_path}"]))
    arm = next(a for a in plan.spec.arms if a["name"] == "circle_tanh")
    scen = chunk_scenarios(jobs_of(plan)[0])[0]          # the first scenario, as its chunk runs it
    job = GalleryJob(plan.cfg, arm, plan.defaults, scen, str(tmp_path / "case"), 6, 40)
    paths, status = gallery_case(job)
    assert sorted(paths) == [str(tmp_path / "case.gif"), str(tmp_path / "case.png")] and status
    frames = [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(Image.open(tmp_path / "case.gif"))]
    assert len(frames) == 6
    stack = np.stack(frames)
    still = np.all(stack == stack[0], axis=(0, 3))
    assert still.mean() > 0.8                               # the background is shared by every frame
    changed = [int(np.any(f != frames[0], axis=2).sum()) for f in frames]
    assert changed[0] == 0 and changed[-1] > 0               # the last frame adds the path to the first
    assert not list(tmp_path.glob(".*.part.gif"))            # nothing half-written left beside it
