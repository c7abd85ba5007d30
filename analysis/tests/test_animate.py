"""`animate` replays an individual and writes one GIF frame per recorded step."""

from PIL import Image, ImageSequence

from analysis import animate, load_run, stats

EVERY = 120  # steps per frame: 11 frames for a full 5 s episode at 1/240 s
DPI = 40


def frames_of(path):
    with Image.open(path) as image:
        return image.size, sum(1 for _ in ImageSequence.Iterator(image))


def expected_frames(run, where):
    steps = int(run.metrics["steps"].values[where.generation, where.island, where.index])
    return steps // EVERY + 1  # steps 0, EVERY, 2 EVERY, ... up to the last


def test_animate_the_best(cli, small_run, tmp_path):
    out = tmp_path / "best.gif"
    result = cli("animate", small_run, "--best", "-o", out, "--every", EVERY, "--dpi", DPI)
    assert result.code == 0, result.err
    run = load_run(small_run)
    frames = expected_frames(run, stats.best_location(run))
    assert frames > 2
    size = (round(animate.SIZE[0] * DPI), round(animate.SIZE[1] * DPI))
    assert frames_of(out) == (size, frames)
    assert f"({frames} frames)" in result.out


def test_animate_a_chosen_individual(cli, small_run, tmp_path):
    out = tmp_path / "chosen.gif"
    result = cli("animate", small_run, "--generation", 1, "--island", 1, "--index", 2,
                 "-o", out, "--every", EVERY, "--dpi", DPI, "--fps", 5)  # fmt: skip
    assert result.code == 0, result.err
    run = load_run(small_run)
    _, frames = frames_of(out)
    assert frames == expected_frames(run, stats.location(run, 1, 1, 2))
    with Image.open(out) as image:
        assert image.info["duration"] == 200  # ms per frame at 5 fps


def test_mp4_without_ffmpeg_is_a_clear_error(cli, small_run, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    out = tmp_path / "walker.mp4"
    result = cli("animate", small_run, "-o", out)
    assert result.code == 2
    assert "ffmpeg" in result.err and str(out) in result.err
    assert not out.exists()


def test_other_formats_are_refused(cli, small_run, tmp_path):
    result = cli("animate", small_run, "-o", tmp_path / "walker.png")
    assert result.code == 2 and ".gif or .mp4" in result.err


def test_missing_binary_is_a_clear_error(cli, small_run, tmp_path):
    missing = tmp_path / "evowalk"
    result = cli("animate", small_run, "--evowalk", missing, "-o", tmp_path / "w.gif")
    assert result.code == 2
    assert str(missing) in result.err and "no evowalk binary" in result.err


def test_out_of_range_individual_is_a_clear_error(cli, small_run, tmp_path):
    result = cli("animate", small_run, "--index", 8, "-o", tmp_path / "w.gif")
    assert result.code == 2
    assert "index 8 is out of range: each island has individuals 0 to 7" in result.err


def test_a_trajectory_on_terrain_carries_its_ground_and_pushes(evowalk, tmp_path):
    """A trajectory of rough ground with obstacles and pushes: the ground lines follow the
    heights, boxes near the walker are drawn, and each push shows for a moment."""
    import subprocess

    import numpy as np

    job = tmp_path / "rough.toml"
    job.write_text(
        '[terrain]\nkind = "rough"\namplitude = 0.2\nstart = 0.0\nobstacles = 400\nlength = 6.0\n'
        "width = 3.0\n[perturbation]\npush_impulse = 4.0\npush_interval = 0.5\n"
        "[sim]\nmax_time = 1.2\n"
    )
    trajectory = tmp_path / "t.h5"
    genome = "500,80,-30,40,0,500,25,-80,1,1.2,2,3,0,1"
    subprocess.run([str(evowalk), "evaluate", "--job", str(job), "--genome", genome,
                    "--trajectory", str(trajectory)], check=True, capture_output=True)  # fmt: skip
    t = animate.load_trajectory(trajectory)
    assert t.ground is not None and t.ground.heights.ndim == 2
    assert len(t.ground.box_centre) == 400
    np.testing.assert_allclose(t.push_time, [0.5, 1.0])
    np.testing.assert_allclose(np.linalg.norm(t.push_impulse, axis=1), [4.0, 4.0])
    # The grid's lines lie on the ground: heights vary along them, as the terrain does.
    segments = np.array(animate._grid(np.array([3.0, 0.0, 0.0]), t.ground))
    assert np.ptp(segments[:, :, 2]) > 0.05
    x, z = segments[:, 0, 0], -segments[:, 0, 1]
    np.testing.assert_allclose(segments[:, 0, 2], t.ground.height(x, z))
    out = tmp_path / "rough.gif"
    animate.render(t, "rough", out, dpi=DPI)
    assert frames_of(out)[1] == len(t.time)
