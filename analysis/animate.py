"""Replaying an individual with `evowalk evaluate --trajectory` and rendering the walker in 3D."""

import importlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .dependencies import missing_modules

try:
    import h5py
    import numpy as np
    from matplotlib import animation
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
    from PIL import Image
except ImportError as error:
    raise missing_modules(__name__, error) from None

from .errors import AnalysisError
from .plot import new_figure

REPOSITORY = Path(__file__).resolve().parent.parent
# A checkout has the package beside the sources; an installed copy sits among other packages.
CHECKOUT = (REPOSITORY / "CMakeLists.txt").is_file()
DEFAULT_BINARY = REPOSITORY / "build" / "release" / "evowalk"
HOW_TO_GET_EVOWALK = (
    "build it (cmake --workflow --preset release), install it (cmake --install) or put it on "
    "PATH, or name it with --evowalk PATH or $EVOWALK"
)

FPS = 20
DPI = 80
SIZE = (6.4, 4.8)  # inches
MAX_FRAMES = 300  # the default --every speeds up long episodes to stay within this
VIEW = 1.2  # m: the camera shows this far around the walker horizontally
GRID = 0.5  # m between the lines on the ground
GROUND_STEP = 0.1  # m: pieces of a ground line over terrain
PUSH_SHOWN = 0.3  # s a push's arrow stays
PUSH_SCALE = 0.1  # m of arrow per N s of impulse
LIGHT = np.array([0.4, -0.5, 0.77])  # direction towards the light, plot coordinates (z up)

BOX, CAPSULE = 0, 1  # shapes/kind in a trajectory file
HEAD_COLOR = (0.9, 0.8, 0.45)
ACTIVE_LEG_COLOR = (0.95, 0.55, 0.15)

# Faces of a box by corner index, corner c at (+-x, +-y, +-z) from the bits of c.
_BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


@dataclass
class Trajectory:
    """A recorded episode: the pose of every body at each frame, and the shapes to draw."""

    time: np.ndarray  # [frame] s
    position: np.ndarray  # [frame, body, 3], x forward, y up, z right
    orientation: np.ndarray  # [frame, body, 4] quaternion x, y, z, w
    active_leg: np.ndarray  # [frame]
    body_names: list
    shape_body: np.ndarray  # [shape]
    shape_kind: np.ndarray  # [shape] BOX or CAPSULE (along x)
    shape_offset: np.ndarray  # [shape, 3] centre in the body frame
    shape_size: np.ndarray  # [shape, 3] box half extents; capsule radius, half length
    result: dict  # fitness and metrics of the episode
    ground: "Ground" = None  # the scenario's terrain; None: the plane y = 0
    push_time: np.ndarray = None  # [push] s
    push_impulse: np.ndarray = None  # [push, 3] N s


@dataclass
class Ground:
    """A scenario's terrain: a height grid (empty for the plane y = 0) and static boxes."""

    heights: np.ndarray  # [z, x] m
    origin: tuple  # (x, z) of heights[0, 0]
    cell: float  # m between grid points
    box_centre: np.ndarray  # [box, 3]
    box_half: np.ndarray  # [box, 3]

    def height(self, x, z):
        """Ground height at evowalk coordinates (x, z), bilinear in the grid (0 off it)."""
        x, z = np.asarray(x, float), np.asarray(z, float)
        if self.heights.size == 0:
            return np.zeros(np.broadcast(x, z).shape)
        nz, nx = self.heights.shape
        u, w = (x - self.origin[0]) / self.cell, (z - self.origin[1]) / self.cell
        inside = (u >= 0) & (w >= 0) & (u <= nx - 1) & (w <= nz - 1)
        i = np.clip(np.floor(u).astype(int), 0, nx - 2)
        k = np.clip(np.floor(w).astype(int), 0, nz - 2)
        fu, fw = np.clip(u - i, 0, 1), np.clip(w - k, 0, 1)
        h = self.heights
        a = h[k, i] + (h[k, i + 1] - h[k, i]) * fu
        b = h[k + 1, i] + (h[k + 1, i + 1] - h[k + 1, i]) * fu
        return np.where(inside, a + (b - a) * fw, 0.0)


def _ground(f):
    """The terrain of a trajectory file (schema version 2), None for the plane or older files."""
    if "terrain" not in f:
        return None
    heights = f["terrain/heights"][()]
    boxes = f["terrain/box_centre"][()]
    if heights.size == 0 and len(boxes) == 0:
        return None
    origin = f["terrain/origin"][()]
    return Ground(heights, (float(origin[0]), float(origin[1])), float(f["terrain/cell"][0]),
                  boxes, f["terrain/box_half"][()])


def find_evowalk(explicit=None):
    """The evowalk binary: `explicit` (--evowalk), else $EVOWALK, else the binary recorded when
    the package was installed, else build/release/evowalk of a checkout, else evowalk on PATH.

    A binary named by --evowalk or $EVOWALK must be there (it is never second-guessed); the
    others are tried in turn, and the error lists them all.
    """
    for source, value in (("--evowalk", explicit), ("$EVOWALK", os.environ.get("EVOWALK"))):
        if value:
            path = Path(value)
            problem = _not_a_binary(path)
            if problem:
                raise AnalysisError(f"{path}: no evowalk binary there ({source}: {problem}); "
                                    f"{HOW_TO_GET_EVOWALK}")  # fmt: skip
            return path
    tried = ["no --evowalk", "$EVOWALK unset"]
    candidates = []
    installed = installed_binary()
    if installed:
        candidates.append(("recorded at install", Path(installed)))
    else:
        tried.append("no binary recorded at install")
    if CHECKOUT:
        candidates.append(("the checkout's release build", DEFAULT_BINARY))
    for source, path in candidates:
        problem = _not_a_binary(path)
        if not problem:
            return path
        tried.append(f"{path} ({source}): {problem}")
    on_path = shutil.which("evowalk")
    if on_path:
        return Path(on_path)
    tried.append("no evowalk on PATH")
    raise AnalysisError(f"no evowalk binary found ({', '.join(tried)}); {HOW_TO_GET_EVOWALK}")


def installed_binary():
    """The binary `cmake --install` recorded in the installed package (_installed.py), or None;
    a checkout has no such record."""
    name = f"{__package__}._installed"
    try:
        installed = importlib.import_module(name)
    except ModuleNotFoundError as error:
        if error.name != name:
            raise
        return None
    return getattr(installed, "EVOWALK", None)


def _not_a_binary(path):
    """Why `path` is not an executable file, or None if it is one."""
    if not path.exists():
        return "no such file"
    if not path.is_file():
        return "not a file"
    if not os.access(path, os.X_OK):
        return "not executable"
    return None


def record(evowalk, run_path, where, every, out_path):
    """Replays one logged individual, recording every `every`-th step to out_path."""
    command = [
        str(evowalk), "evaluate", "--from", str(run_path),
        "--generation", str(where.generation), "--island", str(where.island),
        "--index", str(where.index),
        "--trajectory", str(out_path), "--trajectory-every", str(every),
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        message = (done.stderr.strip() or done.stdout.strip() or "no output").replace("\n", "; ")
        raise AnalysisError(
            f"{run_path}: evowalk evaluate failed (exit {done.returncode}): {message}",
            exit_code=1 if done.returncode == 1 else 2,
        )


def load_trajectory(path):
    """Reads a trajectory file written by `evowalk evaluate --trajectory`."""
    with h5py.File(path, "r") as f:
        return Trajectory(
            time=f["time"][()],
            position=f["position"][()],
            orientation=f["orientation"][()],
            active_leg=f["active_leg"][()],
            body_names=[n.decode() if isinstance(n, bytes) else n for n in f["bodies/name"][()]],
            shape_body=f["shapes/body"][()],
            shape_kind=f["shapes/kind"][()],
            shape_offset=f["shapes/offset"][()],
            shape_size=f["shapes/size"][()],
            result=json.loads(f.attrs["result"]),
            ground=_ground(f),
            push_time=f["pushes/step"][()] * float(f.attrs["timestep"])
            if "pushes" in f
            else np.zeros(0),
            push_impulse=f["pushes/impulse"][()] if "pushes" in f else np.zeros((0, 3)),
        )


def default_every(run, where, fps):
    """Steps per frame: real time at `fps`, faster if the episode would exceed MAX_FRAMES."""
    timestep = float(run.job["sim"]["timestep"])
    steps = int(run.metrics["steps"].values[where.generation, where.island, where.index])
    real_time = max(1, round(1.0 / (fps * timestep)))
    return max(real_time, math.ceil(steps / (MAX_FRAMES - 1)))


def check_output(path):
    """Refuses an output format this machine cannot write, before anything runs."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise AnalysisError(f"{path}: an animation is written as .gif or .mp4")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnalysisError(
            f"{path}: writing MP4 needs ffmpeg, which is not on PATH "
            "(apt-get install ffmpeg); write a .gif instead"
        )


def animate(run, where, out_path, evowalk, fps=FPS, every=None, dpi=DPI, keep=None):
    """Replays the individual at `where` and writes its animation; returns the frame count. The
    trajectory recorded for it is kept at `keep` if given."""
    check_output(out_path)
    every = every or default_every(run, where, fps)
    with tempfile.TemporaryDirectory(prefix="evowalk-animate-") as scratch:
        trajectory_path = Path(keep) if keep else Path(scratch) / "trajectory.h5"
        record(evowalk, run.path, where, every, trajectory_path)
        trajectory = load_trajectory(trajectory_path)
    hud = f"generation {where.generation}  island {where.island}  individual {where.index}"
    render(trajectory, hud, out_path, fps, dpi)
    return len(trajectory.time)


def record_trial(evowalk, adaptation, trial, every, out_path):
    """Replays an adaptation (`evowalk adapt --replay`), recording trial `trial`'s episode."""
    command = [str(evowalk), "adapt", "--replay", str(adaptation.path), "--trajectory",
               str(out_path), "--trajectory-trial", str(trial), "--trajectory-every", str(every)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        message = (done.stderr.strip() or done.stdout.strip() or "no output").replace("\n", "; ")
        raise AnalysisError(
            f"{adaptation.path}: evowalk adapt --replay failed (exit {done.returncode}): "
            f"{message}", exit_code=1 if done.returncode == 1 else 2,
        )  # fmt: skip


def animate_adaptation(adaptation, out_path, evowalk, fps=FPS, every=None, dpi=DPI):
    """The damaged walker before adaptation (trial 0: for ite and best, the map's best elite,
    unadapted; for random and ga their first trial) beside it after (the best trial), replayed
    from the adaptation's log, as one GIF; returns the frame count."""
    check_output(out_path)
    if Path(out_path).suffix.lower() == ".mp4":
        raise AnalysisError(f"{out_path}: an adaptation's before and after is written as .gif")
    trials = (0, adaptation.best_trial)
    if every is None:
        timestep = float(adaptation.job["sim"]["timestep"])
        steps = int(np.max(adaptation.trials["steps"][list(trials)]))
        every = max(max(1, round(1.0 / (fps * timestep))), math.ceil(steps / (MAX_FRAMES - 1)))
    with tempfile.TemporaryDirectory(prefix="evowalk-animate-") as scratch:
        recorded = []
        for k, trial in enumerate(trials):
            path = Path(scratch) / f"trial{k}.h5"
            record_trial(evowalk, adaptation, trial, every, path)
            recorded.append(load_trajectory(path))
    damage = adaptation.damage_text()
    # For ite and best trial 0 is the map's best elite, unadapted; for the others a first try.
    first = ("the map's best, unadapted" if adaptation.method in ("ite", "best")
             else f"{adaptation.method}'s first trial")  # fmt: skip
    titles = (f"before: trial 0, {first}\n{damage}",
              f"after: trial {trials[1]}, the best of {adaptation.count} ({adaptation.method})")
    scenes = [_Scene(t, title) for t, title in zip(recorded, titles)]
    frames = max(len(t.time) for t in recorded)
    images = []
    for frame in range(frames):
        pair = []
        for scene, t in zip(scenes, recorded):
            scene.draw(min(frame, len(t.time) - 1))
            pair.append(scene.image(dpi).convert("RGB"))
        joined = Image.new("RGB", (sum(i.width for i in pair), max(i.height for i in pair)))
        joined.paste(pair[0], (0, 0))
        joined.paste(pair[1], (pair[0].width, 0))
        images.append(joined.convert("P", palette=Image.ADAPTIVE))
    try:
        images[0].save(out_path, save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0)  # fmt: skip
    except OSError as error:
        raise AnalysisError(f"{out_path}: cannot write the animation ({error})") from None
    return frames


def render(trajectory, title, out_path, fps=FPS, dpi=DPI):
    """Draws each frame of the trajectory with a camera following the body, to GIF or MP4."""
    scene = _Scene(trajectory, title)
    if Path(out_path).suffix.lower() == ".mp4":
        writer = animation.FFMpegWriter(fps=fps)
        try:
            with writer.saving(scene.figure, str(out_path), dpi):
                for frame in range(len(trajectory.time)):
                    scene.draw(frame)
                    writer.grab_frame()
        except (subprocess.CalledProcessError, OSError) as error:
            raise AnalysisError(f"{out_path}: ffmpeg failed ({error})", exit_code=1) from None
        return
    frames = []
    for frame in range(len(trajectory.time)):
        scene.draw(frame)
        frames.append(scene.image(dpi))
    try:
        frames[0].save(out_path, save_all=True, append_images=frames[1:],
                       duration=round(1000 / fps), loop=0)
    except OSError as error:
        raise AnalysisError(f"{out_path}: cannot write the animation ({error})") from None


class _Scene:
    """The walker's polygons, the ground grid and the heads-up display on one 3D axes."""

    def __init__(self, trajectory, title):
        self.trajectory = trajectory
        self.title = title
        self.local, self.face_body, face_kind = _walker_faces(trajectory)
        self.colors = _face_colors(trajectory, self.face_body, face_kind)
        self.figure = new_figure(SIZE)
        self.figure.set_layout_engine(None)
        ax = self.figure.add_axes((0, 0, 1, 1), projection="3d")
        ax.set_axis_off()
        ax.view_init(elev=20, azim=-60)
        ax.set_box_aspect((2 * VIEW, 2 * VIEW, VIEW), zoom=1.4)
        # The ground is always behind the walker; the walker's faces are sorted among themselves.
        ax.computed_zorder = False
        self.ax = ax
        self.ground = Line3DCollection([], colors="0.65", linewidths=0.6, zorder=1)
        ax.add_collection3d(self.ground)
        # Steps and obstacles; matplotlib clips nothing in 3D, so only those in view are drawn.
        self.boxes = Poly3DCollection([], edgecolors="0.4", linewidths=0.3, zorder=1)
        ax.add_collection3d(self.boxes)
        self.walker = Poly3DCollection([], edgecolors="0.2", linewidths=0.3, zorder=2)
        ax.add_collection3d(self.walker)
        self.push = Line3DCollection([], colors="red", linewidths=2.5, zorder=3)
        ax.add_collection3d(self.push)
        self.hud = self.figure.text(0.02, 0.97, "", va="top", family="monospace", fontsize=9)
        self.start = trajectory.position[0, 0]

    def draw(self, frame):
        t = self.trajectory
        rotation = _rotations(t.orientation[frame])
        world = np.einsum("fij,fvj->fvi", rotation[self.face_body], self.local)
        world += t.position[frame][self.face_body][:, None, :]
        polygons = _to_plot(world)
        self.walker.set_verts(list(polygons))
        self.walker.set_facecolor(_shade(polygons, self.colors[frame]))
        centre = _to_plot(t.position[frame, 0])
        self.ground.set_segments(_grid(centre, t.ground))
        # A push shows as an arrow at the body for PUSH_SHOWN seconds, PUSH_SCALE m per N s.
        recent = (t.push_time <= t.time[frame]) & (t.push_time > t.time[frame] - PUSH_SHOWN)
        body = t.position[frame, 0]
        self.push.set_segments(
            [_to_plot(np.stack([body - PUSH_SCALE * p, body])) for p in t.push_impulse[recent]]
        )
        floor = 0.0 if t.ground is None else float(t.ground.height(body[0], body[2]))
        if t.ground is not None and len(t.ground.box_centre) > 0:
            near = np.all(np.abs(t.ground.box_centre[:, [0, 2]] - body[[0, 2]]) < VIEW, axis=1)
            centres, halves = t.ground.box_centre[near], t.ground.box_half[near]
            # Slabs across the whole width are cut to the view.
            halves = halves.copy()
            halves[:, 2] = np.minimum(halves[:, 2], VIEW)
            centres = centres.copy()
            centres[:, 2] = np.where(halves[:, 2] >= VIEW, body[2], centres[:, 2])
            faces = [_to_plot(c + _box(h)) for c, h in zip(centres, halves)]
            faces = np.concatenate(faces) if faces else np.zeros((0, 4, 3))
            self.boxes.set_verts(list(faces))
            self.boxes.set_facecolor(_shade(faces, np.tile([0.75, 0.7, 0.6], (len(faces), 1))))
        self.ax.set_xlim(centre[0] - VIEW, centre[0] + VIEW)
        self.ax.set_ylim(centre[1] - VIEW, centre[1] + VIEW)
        self.ax.set_zlim(floor, floor + VIEW)
        distance = t.position[frame, 0, 0] - self.start[0]
        time = t.time[frame]
        speed = max(distance, 0.0) / time if time > 0 else 0.0
        self.hud.set_text(
            f"{self.title}\n"
            f"fitness   {t.result['fitness']:.4f}\n"
            f"distance  {distance:7.2f} m\n"
            f"speed     {speed:7.2f} m/s\n"
            f"time      {time:7.2f} s"
        )

    def image(self, dpi):
        """The current frame as an 8-bit palette image."""
        self.figure.set_dpi(dpi)
        canvas = self.figure.canvas
        canvas.draw()
        rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba())
        return rgba.convert("RGB").convert("P", palette=Image.ADAPTIVE)


def _walker_faces(t):
    """Every shape as quadrilaterals in its body's frame: [face, 4, 3], and the body and shape
    kind of each face."""
    faces, bodies, kinds = [], [], []
    for body, kind, offset, size in zip(t.shape_body, t.shape_kind, t.shape_offset, t.shape_size):
        quads = _box(size) if kind == BOX else _capsule(size[0], size[1])
        faces.append(quads + offset)
        bodies.extend([body] * len(quads))
        kinds.extend([kind] * len(quads))
    return np.concatenate(faces), np.array(bodies), np.array(kinds)


def _box(half):
    corners = np.array([[(c >> 2) & 1, (c >> 1) & 1, c & 1] for c in range(8)]) * 2 - 1
    return (corners * half)[np.array(_BOX_FACES)]


def _capsule(radius, half_length, around=12, cap=4):
    """A capsule along x as quads: rings of `around` points, `cap` rings per hemisphere."""
    angles = np.linspace(0, np.pi / 2, cap + 1)
    profile = [(-half_length - radius * np.cos(a), radius * np.sin(a)) for a in angles]
    profile += [(half_length + radius * np.cos(a), radius * np.sin(a)) for a in angles[::-1]]
    turn = np.linspace(0, 2 * np.pi, around + 1)
    rings = np.array([[(x, r * np.cos(u), r * np.sin(u)) for u in turn] for x, r in profile])
    quads = [
        (rings[i, j], rings[i, j + 1], rings[i + 1, j + 1], rings[i + 1, j])
        for i in range(len(profile) - 1)
        for j in range(around)
    ]
    return np.array(quads)


def _face_colors(t, face_body, face_kind):
    """RGB of every face at every frame [frame, face]: the head and the active leg stand out."""
    base = np.array([_body_color(name) for name in t.body_names])[face_body]
    base[face_kind == CAPSULE] = HEAD_COLOR
    # The leg of each body; the main body belongs to none (and -1 is "no active leg").
    legs = np.array([-2] + [(b - 1) // 2 for b in range(1, len(t.body_names))])[face_body]
    colors = np.repeat(base[None], len(t.time), axis=0)
    colors[legs[None, :] == t.active_leg[:, None]] = ACTIVE_LEG_COLOR
    return colors


def _body_color(name):
    if name == "body":
        return (0.35, 0.5, 0.75)
    return (0.3, 0.3, 0.35) if name.endswith("_upper") else (0.55, 0.55, 0.6)


def _rotations(quaternions):
    """Rotation matrices [n, 3, 3] of unit quaternions [n, 4] (x, y, z, w)."""
    x, y, z, w = quaternions.T
    return np.stack(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    ).transpose(2, 0, 1)


def _to_plot(points):
    """evowalk's frame (x forward, y up, z right) to matplotlib's (x, y, z up), a rotation."""
    return np.stack([points[..., 0], -points[..., 2], points[..., 1]], axis=-1)


def _shade(polygons, colors):
    """Face colours lit by LIGHT: a quad's normal from the cross product of its diagonals."""
    normal = np.cross(polygons[:, 2] - polygons[:, 0], polygons[:, 3] - polygons[:, 1])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    light = np.abs(normal @ LIGHT)[:, None] / np.where(length > 0, length, 1)
    return np.clip(colors * (0.45 + 0.55 * light), 0, 1)


def _grid(centre, ground=None):
    """Ground lines every GRID metres around the camera's centre, plot coordinates; on terrain
    they follow its heights, in pieces of GROUND_STEP metres."""
    reach = VIEW
    segments = []
    for axis in (0, 1):
        first = math.ceil((centre[axis] - reach) / GRID) * GRID
        for value in np.arange(first, centre[axis] + reach, GRID):
            if ground is None or ground.heights.size == 0:
                start, end = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
                start[axis] = end[axis] = value
                other = 1 - axis
                start[other], end[other] = centre[other] - reach, centre[other] + reach
                segments.append((start, end))
                continue
            along = np.arange(centre[1 - axis] - reach, centre[1 - axis] + reach, GROUND_STEP)
            points = np.zeros((len(along), 3))
            points[:, axis] = value
            points[:, 1 - axis] = along
            # Plot (x, y) is evowalk's (x, -z).
            points[:, 2] = ground.height(points[:, 0], -points[:, 1])
            segments.extend(zip(points[:-1], points[1:]))
    return segments
