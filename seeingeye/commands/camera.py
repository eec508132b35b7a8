"""`seeingeye camera calibrate`: the launch file's `[camera_gps]` table from one frame of the
empty floor.

The frame comes from any frame source the camera process knows (`camera_gps/frames.py`:
`device:N`, `video:PATH`, `image:PATH` or a bare image path, `MODULE:FACTORY`). The floor
points are proposed by `camera_gps.calibration.propose` (the floor's corners and the black
strips' corners, matched to the map's), or read from a file of points a person marked
(`--clicks`, on the picture `--grid` draws). The command prints the fit's reprojection error,
the cells whose obstacles seen through it differ from the map, and the table, as TOML, to
stdout and to PREFIX.toml; PREFIX-check.png shows the map's cell grid projected over the frame,
the differing cells outlined in red and the points used. With `--launch FILE --write` the table
replaces the launch file's own (its `source` kept), after checking that nothing else changed
and that the file still loads.

With a lens — the launch file's `[camera_gps]` lens_matrix and distortion, or `--lens
FILE.toml` (what `seeingeye camera lens --out` writes; it wins over the launch file's) — the
points are proposed on the frame undistorted and written as pixels of the raw frame, as the
lens shows them (as a launch file's points with a lens are); the fit and its reprojection
error are in undistorted pixels; the table carries the two lens keys, and the check picture's
grid is drawn through the lens, curved as the frame's lines are. Clicked points are pixels of
the raw frame too (the `--grid` picture is the raw frame).

A clicks file holds one point a line, `#` starting a comment:

    612.5 480.0 1.0 1.3     u v (pixels) and x y (floor metres)
    31.5 22.0 <1, 1>        u v and a map corner ⟨k, j⟩: cell ⟨k, j⟩'s corner nearest the
                            floor's origin, at x = (k − 1) · 0.1 m, y = (j − 1) · 0.1 m

or is a TOML file with `points = [[u, v, x, y], …]` (at the top or in `[camera_gps]`), such as
a PREFIX.toml written before.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike

from base.camera import Camera
from base.errors import InputError
from base.floor import CELL
from base.grid import cell_label
from base.launchfile import CameraSetup, LaunchConfig, camera_setup, lens_keys, load
from base.mapfile import read_map
from camera_gps.calibration import (
    LensModel,
    Point,
    Proposal,
    Vertex,
    differing_cells,
    fitted,
    propose,
    reprojection_errors,
    spread,
)
from seeingeye import palette

MAX_WRITTEN = 64  # points written to the table: spread over the floor
GRID_STEP = 50  # pixels between the --grid picture's lines
SHOWN = 20  # differing cells listed by name
WARM_UP, AVERAGED = 10, 8  # a live camera's frames skipped, then averaged


def calibrate(args: argparse.Namespace) -> int:
    if (args.map is None) == (args.launch is None):
        raise InputError("camera calibrate: give the floor's map, --map FILE or --launch FILE")
    if args.write and args.launch is None:
        raise InputError("camera calibrate: --write needs --launch FILE (the file to write)")
    setup = CameraSetup()
    map_path = Path(args.map) if args.map else None
    if args.launch:
        map_path, setup = _launch_file(Path(args.launch))
    assert map_path is not None
    truth = read_map(map_path)
    height = args.height if args.height is not None else setup.height
    nadir = _nadir(args.nadir) if args.nadir else setup.nadir
    lens: LensModel | None = None
    if args.lens:
        lens = _lens_file(Path(args.lens))
    elif setup.lens_matrix is not None and setup.distortion is not None:
        lens = (setup.lens_matrix, setup.distortion)
    source = args.source or _launch_source(setup.source)
    if not source:
        raise InputError(
            "camera calibrate: --source is needed: device:N, video:PATH, image:PATH (or a "
            ".png, .jpg or .npy file) or MODULE:FACTORY"
        )
    prefix = Path(args.out or "calibration")
    check = prefix.with_name(prefix.name + "-check.png")
    toml = prefix.with_name(prefix.name + ".toml")
    inputs = [args.launch, args.clicks, args.lens, source.removeprefix("image:")]
    for out in (check, toml):
        if any(name and out.resolve() == Path(name).resolve() for name in inputs):
            raise InputError(f"--out {prefix}: {out} is one of the inputs: another PREFIX")
    frame = grab(source, map_path, args.launch)
    if args.grid:
        _write_png(Path(args.grid), grid_picture(frame))
        print(
            f"{args.grid}: the frame with a pixel grid every {GRID_STEP} px; write the floor "
            "points you read off it one a line, 'u v x y' (floor metres) or 'u v <k, j>' "
            "(map corners), and give the file back with --clicks FILE"
        )
        if not args.clicks:
            return 0
    vertices: list[Vertex | None]
    view: tuple[int, int] | None = None  # the undistorted canvas the points were proposed on
    if args.clicks:
        points, lines = read_clicks(Path(args.clicks), truth.shape)
        vertices = [None] * len(points)
        origin = f"{len(points)} points from {args.clicks}"
    else:
        try:
            proposal = propose(frame, truth, lens)
        except InputError as err:
            hint = "mark points by hand instead"
            if lens is None and str(err).startswith("only "):  # few corners where expected
                hint = "does the lens bend the floor's lines? give it, --lens FILE.toml; or "
                hint += "mark points by hand"
            raise InputError(f"{err}; {hint}: --grid OUT.png, then --clicks FILE") from err
        points, lines, vertices = proposal.points, [], list(proposal.vertices)
        view = proposal.view
        origin = _proposed(proposal, truth.shape)
    size = (frame.shape[1], frame.shape[0])
    kept = spread(points, MAX_WRITTEN)
    written = [_rounded(points[i]) for i in kept]
    try:
        camera, _ = fitted(written, truth.shape, size, height=height, nadir=nadir, lens=lens)
    except InputError as err:
        said = _blamed(err, points, lines, args.clicks, truth.shape, size, lens)
        raise InputError(said) from None
    misses = reprojection_errors(camera, points)
    differing = differing_cells(frame, camera, truth)
    _write_png(check, check_picture(frame, camera, truth.shape, differing, points))
    report = [
        f"seeingeye camera calibrate: {source}, {size[0]} × {size[1]} px; {map_path} "
        f"({truth.shape[0]} × {truth.shape[1]} cells)",
    ]
    if lens is not None:
        report.append(_lens_said(lens, args.lens or args.launch, view))
    report += [
        origin,
        f"reprojection error of the {len(points)} points through the {len(written)} written"
        + (" (in undistorted pixels)" if lens is not None else "")
        + f": median {np.median(misses):.2f} px, worst {misses.max():.2f} px",
        _compared(differing, truth.size) + f" (drawn in {check})",
    ]
    labels = [vertices[i] for i in kept]
    text = table_text(report, height, nadir, written, labels, lens)
    _write_text(toml, text)
    print(text, end="")
    if args.write:
        splice(Path(args.launch), written, height, nadir, labels, lens)
        kept_lens = ", and the lens used" if lens is not None else ""
        print(f"# written into {args.launch}'s [camera_gps] table (its source kept{kept_lens})")
    else:
        keys = "height, nadir, lens_matrix, distortion and points" if lens else None
        print(
            f"# written to {toml}: paste the table into the launch file in place of its "
            f"[camera_gps] {keys or 'height, nadir and points'} (keep its source), or run "
            "again with --launch FILE --write"
        )
    return 0


# -- the input: the launch file, the frame, the clicks -------------------------------------


def _toml(path: Path, what: str) -> dict[str, Any]:
    """A TOML file's contents; InputError (one line) when it is missing or not TOML."""
    if not path.is_file():
        raise InputError(f"{what}{path}: no such file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{what}{path}: not a TOML file: {err}") from err


def _launch_file(path: Path) -> tuple[Path, CameraSetup]:
    """What the calibration needs of a launch file: its map and its [camera_gps] table,
    checked as the launch file reader checks it (not by base.launchfile.load, which refuses a
    file whose old points are off — the very file one recalibrates)."""
    data = _toml(path, "")
    if not isinstance(data.get("map"), str):
        raise InputError(f"{path}: no 'map'")
    setup = camera_setup(str(path), path.parent, data.get("camera_gps", {}))
    return (path.parent / data["map"]).resolve(), setup


def _lens_file(path: Path) -> LensModel:
    """The lens of a TOML file's lens_matrix and distortion: at its top, as `seeingeye camera
    lens --out` writes them, or in its [camera_gps] table (a launch file's)."""
    data = _toml(path, "--lens ")
    table = data.get("camera_gps")
    where = f"{path}: [camera_gps]"
    if not isinstance(table, dict) or not {"lens_matrix", "distortion"} & set(table):
        table, where = data, f"{path}:"
    lens_matrix, distortion = lens_keys(where, table)
    if lens_matrix is None or distortion is None:
        raise InputError(
            f"--lens {path}: no lens_matrix and distortion in it (`seeingeye camera lens "
            "--out FILE.toml` writes them)"
        )
    return lens_matrix, distortion


def _launch_source(source: int | str) -> str:
    """The launch file's own camera as a source name, or ""."""
    if isinstance(source, int) and not isinstance(source, bool):
        return f"device:{source}"
    if not isinstance(source, str) or not source:
        return ""
    from camera_gps.frames import IMAGES

    return f"image:{source}" if source.lower().endswith(IMAGES) else f"video:{source}"


def _nadir(text: str) -> tuple[float, float]:
    try:
        x, y = (float(part) for part in text.split(","))
    except ValueError:
        raise InputError(f"--nadir {text!r}: expected X,Y (floor metres)") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"--nadir {text!r}: expected X,Y (floor metres)")
    return x, y


class _Unplugged:
    """The bus a MODULE:FACTORY source is given here: it carries nothing (the calibration
    takes the empty floor only)."""

    def __getattr__(self, name: str) -> Any:
        return lambda *args, **kwargs: None


def grab(spec: str, map_path: Path, launch: str | None) -> np.ndarray:
    """The empty-floor frame of the source `spec`; a source that cannot give one is an
    InputError of one line."""
    from camera_gps.frames import IMAGES, open_source

    config: LaunchConfig | None = None
    camera: Camera | None = None
    if ":" in spec and spec.partition(":")[0] not in ("device", "video", "image"):
        try:  # a factory may need the mission's config and camera
            config = load(launch) if launch else None
        except InputError:
            config = None
        config = config or LaunchConfig(name="calibrate", map=str(map_path), robots=[])
        camera = config.camera_gps.camera(config.floor)
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)  # ours is the one line
    try:
        still = spec.lower().endswith(IMAGES) and not spec.startswith("video:")
        if spec.startswith("image:") or still:
            path = Path(spec.removeprefix("image:"))
            if not path.is_file():
                raise InputError(f"--source {spec}: no such image file")
        if spec.startswith("video:") and "://" not in spec and not Path(spec[6:]).is_file():
            raise InputError(f"--source {spec}: no such video file")
        source = open_source(spec, config, camera, _Unplugged())  # type: ignore[arg-type]
        frame = source.empty()
        if spec.startswith("device:"):  # a live camera: past its first frames (exposure
            # settling), the mean of a few, with less noise
            shots = [frame]
            for _ in range(WARM_UP + AVERAGED - 1):
                later = source.frame()
                if later is not None and later.shape == frame.shape:
                    shots.append(later)
            shots = shots[-AVERAGED:]
            frame = np.mean(shots, axis=0).round().astype(np.uint8)
    except SystemExit as stop:
        said = re.sub(r"^camera: (--frames '[^']*': )?", "", str(stop.code))
        raise InputError(f"--source {spec}: {said}") from None
    finally:
        cv2.utils.logging.setLogLevel(level)
    if frame is None or frame.ndim != 2 or frame.size == 0:
        raise InputError(f"--source {spec}: no frame")
    return frame


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_CLICK = re.compile(rf"\s*({_NUMBER})[\s,]+({_NUMBER})[\s,]+(.*?)\s*")
_METRES = re.compile(rf"({_NUMBER})[\s,]+({_NUMBER})")
_CORNER = re.compile(r"[<⟨]\s*(\d+)\s*,\s*(\d+)\s*[>⟩]")


def read_clicks(path: Path, shape: tuple[int, int]) -> tuple[list[Point], list[int]]:
    """Marked points from a clicks file (see the module's text), and each one's line."""
    if not path.is_file():
        raise InputError(f"{path}: no such clicks file")
    text = path.read_text(encoding="utf-8", errors="replace")
    if re.search(r"^\s*points\s*=", text, re.MULTILINE):
        return _toml_clicks(path, text)
    points: list[Point] = []
    lines: list[int] = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        click = _CLICK.fullmatch(line)
        corner = _CORNER.fullmatch(click.group(3)) if click else None
        metres = _METRES.fullmatch(click.group(3)) if click else None
        if click is None or (corner is None and metres is None):
            raise InputError(
                f"{path}:{number}: expected 'u v x y' (pixels, floor metres) or 'u v <k, j>' "
                f"(a map corner), got {line!r}"
            )
        u, v = float(click.group(1)), float(click.group(2))
        if corner is not None:
            k, j = int(corner.group(1)), int(corner.group(2))
            if not (1 <= k <= shape[0] + 1 and 1 <= j <= shape[1] + 1):
                raise InputError(
                    f"{path}:{number}: corner ⟨{k}, {j}⟩ is off the {shape[0]} × {shape[1]} "
                    f"map (corners ⟨1, 1⟩ to ⟨{shape[0] + 1}, {shape[1] + 1}⟩)"
                )
            x, y = (k - 1) * CELL, (j - 1) * CELL
        else:
            assert metres is not None
            x, y = float(metres.group(1)), float(metres.group(2))
        if not all(math.isfinite(n) for n in (u, v, x, y)):
            raise InputError(f"{path}:{number}: a number is not finite")
        points.append((u, v, x, y))
        lines.append(number)
    return points, lines


def _toml_clicks(path: Path, text: str) -> tuple[list[Point], list[int]]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{path}: not a TOML file: {err}") from err
    table = data.get("camera_gps", data)
    points = table.get("points") if isinstance(table, dict) else None
    good = isinstance(points, list) and all(
        isinstance(p, list)
        and len(p) == 4
        and all(isinstance(n, int | float) and not isinstance(n, bool) for n in p)
        for p in points
    )
    if not good:
        raise InputError(f"{path}: points must be a list of [u, v, x, y]")
    assert isinstance(points, list)
    return [(float(p[0]), float(p[1]), float(p[2]), float(p[3])) for p in points], []


def _blamed(
    err: InputError,
    points: list[Point],
    lines: list[int],
    clicks: str | None,
    shape: tuple[int, int],
    size: tuple[int, int],
    lens: LensModel | None,
) -> str:
    """calibrated's refusal, and, for marked points, the one whose leaving out lets the
    others fit."""
    if not clicks:
        return str(err)
    said = f"{clicks}: {err}"
    if len(points) < 5:
        return said
    for i, point in enumerate(points):
        try:
            others = points[:i] + points[i + 1 :]
            _, miss = fitted(others, shape, size, height=2.5, nadir=None, lens=lens)
        except InputError:
            continue
        where = f"line {lines[i]}" if lines else f"point {i + 1}"
        u, v, x, y = point
        unit = "undistorted px" if lens is not None else "px"
        return (
            f"{said}; without {where} ({u:g} {v:g} {x:g} {y:g}) the others fit within "
            f"{miss.max():.1f} {unit}"
        )
    return said


# -- the fit, compared ----------------------------------------------------------------------


def _rounded(point: Point) -> Point:
    """As written to the table: pixels to 0.1, metres to 0.1 mm."""
    u, v, x, y = point
    return round(u, 1), round(v, 1), round(x, 4) + 0.0, round(y, 4) + 0.0


def _lens_said(lens: LensModel, where: str, view: tuple[int, int] | None) -> str:
    matrix, distortion = lens
    names = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4")
    coefficients = ", ".join(f"{n} {d:.4g}" for n, d in zip(names, distortion, strict=False))
    said = f"the lens of {where}: f {matrix[0]:.1f}, {matrix[4]:.1f} px, {coefficients}; "
    if view is not None:
        return said + (
            f"the points proposed on the frame undistorted ({view[0]} × {view[1]} px), "
            "written as the raw frame's pixels"
        )
    return said + "the points marked are the raw frame's pixels"


def _proposed(proposal: Proposal, shape: tuple[int, int]) -> str:
    rows, cols = shape
    corners = sum(1 for r, c in proposal.vertices if r in (0, rows) and c in (0, cols))
    said = (
        f"{len(proposal.points)} points proposed: {corners} of the floor's 4 corners and "
        f"{len(proposal.points) - corners} strip corners, of the map's "
        f"{proposal.predicted} corners in view"
    )
    if proposal.tied > 1:
        said += (
            f"; the map's obstacles fit {proposal.tied} ways of turning the floor equally: "
            "the one nearest the ideal camera's was taken (check the picture)"
        )
    return said


def _compared(differing: list[Vertex], cells: int) -> str:
    if not differing:
        return f"obstacle grid seen through it: the map's, all {cells} cells"
    named = ", ".join(cell_label(c) for c in differing[:SHOWN])
    more = f" and {len(differing) - SHOWN} more" if len(differing) > SHOWN else ""
    return (
        f"obstacle grid seen through it: {len(differing)} of {cells} cells differ from the "
        f"map: {named}{more}"
    )


# -- the output -----------------------------------------------------------------------------


def _number(value: float) -> str:
    return repr(round(float(value), 4) + 0.0)


def table_text(
    report: list[str],
    height: float,
    nadir: tuple[float, float] | None,
    points: list[Point],
    labels: list[Vertex | None],
    lens: LensModel | None = None,
) -> str:
    """The report as comments, then the [camera_gps] table: height, nadir if given, the lens
    if one was used (its numbers as they were, exactly), the points (pixels to 0.1, each
    with its map corner's label when it has one)."""
    out = [f"# {line}" for line in report]
    out += ["[camera_gps]", f"height = {_number(height)}"]
    if nadir is not None:
        out.append(f"nadir = [{_number(nadir[0])}, {_number(nadir[1])}]")
    if lens is not None:
        for key, numbers in zip(("lens_matrix", "distortion"), lens, strict=True):
            out.append(f"{key} = [{', '.join(repr(float(n) + 0.0) for n in numbers)}]")
    out.append("points = [")
    for (u, v, x, y), label in zip(points, labels, strict=True):
        note = f"  # corner {cell_label(label)}" if label is not None else ""
        out.append(f"    [{u:.1f}, {v:.1f}, {_number(x)}, {_number(y)}],{note}")
    out.append("]")
    return "\n".join(out) + "\n"


def _write_png(path: Path, image: np.ndarray) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        ok = cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    except (OSError, cv2.error):
        ok = False
    if not ok:
        raise InputError(f"{path}: cannot write the PNG")


def _write_text(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InputError(f"{path}: cannot write: {err.strerror}") from err


# -- into the launch file -------------------------------------------------------------------

_HEADER = re.compile(r"\s*\[\[?\s*([A-Za-z0-9_.\"' -]+?)\s*\]\]?\s*(#.*)?")
_SOURCE = re.compile(r"\s*source\s*=\s*[^\[{]*")


def splice(
    path: Path,
    points: list[Point],
    height: float,
    nadir: tuple[float, float] | None,
    labels: list[Vertex | None],
    lens: LensModel | None = None,
) -> None:
    """Replace the launch file's [camera_gps] table by the new one (keeping its source line;
    the lens used, if any, in the table), or add one at the end; written only when the file,
    read back, differs from what it was in that table alone and loads
    (base.launchfile.load)."""

    text = path.read_text(encoding="utf-8")
    before = tomllib.loads(text)
    lines = text.splitlines()
    headers = [(i, m.group(1)) for i, line in enumerate(lines) if (m := _HEADER.fullmatch(line))]
    ours = [i for i, name in headers if name == "camera_gps"]
    unusual = any(
        "camera_gps" in name and name != "camera_gps" for _, name in headers
    ) or re.search(r"^\s*camera_gps\s*[.=]", text, re.MULTILINE)
    if len(ours) > 1 or unusual:
        raise InputError(
            f"{path}: its camera_gps is not one plain [camera_gps] table: paste the table by hand"
        )
    table = table_text([], height, nadir, points, labels, lens).splitlines()
    if ours:
        start = ours[0]
        end = next((i for i, _ in headers if i > start), len(lines))
        kept = [line for line in lines[start + 1 : end] if _SOURCE.fullmatch(line)]
        while end > start + 1 and not lines[end - 1].strip():
            end -= 1  # blank lines before the next table stay
        new = lines[:start] + table[:1] + kept + table[1:] + lines[end:]
    else:
        new = [*lines, "", *table]
    spliced = "\n".join(new) + "\n"
    try:
        after = tomllib.loads(spliced)
    except tomllib.TOMLDecodeError:
        after = None
    expected = dict(before)
    setup = {k: v for k, v in before.get("camera_gps", {}).items() if k == "source"}
    setup["height"] = float(height)
    if nadir is not None:
        setup["nadir"] = [float(nadir[0]), float(nadir[1])]
    if lens is not None:
        setup["lens_matrix"], setup["distortion"] = list(lens[0]), list(lens[1])
    setup["points"] = [list(p) for p in points]
    expected["camera_gps"] = setup
    if after is None or _plain(after) != _plain(expected):
        raise InputError(
            f"{path}: the table could not be put in without changing something else: paste "
            "it by hand"
        )
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".toml", dir=path.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(spliced)
        try:
            load(temporary)
        except InputError as err:
            said = str(err).replace(temporary, str(path))
            raise InputError(f"not written: with the new table, {said}") from None
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def _plain(value: Any) -> Any:
    """TOML data with numbers as floats, for comparing what was meant with what was read."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return value


# -- pictures -------------------------------------------------------------------------------


def _bgr(colour: palette.Colour) -> tuple[int, int, int]:
    return colour[2], colour[1], colour[0]


_FONT = cv2.FONT_HERSHEY_SIMPLEX
_SHIFT = 4  # sub-pixel drawing: coordinates in 1/16 px


def _text(image: np.ndarray, text: str, at: tuple[int, int], scale: float = 0.4) -> None:
    """White text with a black rim, legible on the floor and on the strips."""
    for du in (-1, 0, 1):  # the rim: the same strokes moved (a thicker stroke sets its
        for dv in (-1, 0, 1):  # letters wider apart)
            if du or dv:
                rim = (at[0] + du, at[1] + dv)
                cv2.putText(image, text, rim, _FONT, scale, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(image, text, at, _FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)


def _fixed(points: ArrayLike) -> np.ndarray:
    return np.round(np.asarray(points) * (1 << _SHIFT)).astype(np.int32)


def grid_picture(frame: np.ndarray, step: int = GRID_STEP) -> np.ndarray:
    """The frame with a pixel grid: a line every `step` px, labelled along the top and the
    left and again in a few rows and columns inside, ticks every 10 px along the edges."""
    image = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    height, width = frame.shape
    colour = _bgr(palette.LED)
    overlay = image.copy()
    for u in range(0, width, step):
        cv2.line(overlay, (u, 0), (u, height - 1), colour, 1)
    for v in range(0, height, step):
        cv2.line(overlay, (0, v), (width - 1, v), colour, 1)
    image = cv2.addWeighted(overlay, 0.6, image, 0.4, 0)
    for u in range(0, width, 10):
        cv2.line(image, (u, 0), (u, 4 if u % step else 8), colour, 1)
        cv2.line(image, (u, height - 1), (u, height - (5 if u % step else 9)), colour, 1)
    for v in range(0, height, 10):
        cv2.line(image, (0, v), (4 if v % step else 8, v), colour, 1)
        cv2.line(image, (width - 1, v), (width - (5 if v % step else 9), v), colour, 1)
    # the labels: along the edges, and inside in rows and columns half-way between lines
    for u in range(step, width, step):
        for v in [20, *range(step * 11 // 2, height - 20, step * 6)]:
            _text(image, str(u), (u + 2, v), 0.35)
    for v in range(step, height, step):
        for u in [10, *range(step * 13 // 2, width - 40, step * 8)]:
            _text(image, str(v), (u + 2, v - 3), 0.35)
    _text(image, f"u across, v down; lines every {step} px", (12, height - 14))
    return image


def check_picture(
    frame: np.ndarray,
    camera: Camera,
    shape: tuple[int, int],
    differing: list[Vertex],
    points: list[Point],
) -> np.ndarray:
    """The frame with the map's cell grid projected over it through the fitted camera, the
    cells whose obstacles differ from the map outlined in red, and the points used. With a
    lens the grid goes through it too: its lines curve as the frame's do."""
    image = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    rows, cols = shape
    steps = 16 if camera.lens else 1  # pieces of each cell side drawn (a lens bends them)

    def pixels(x: ArrayLike, y: ArrayLike) -> np.ndarray:
        u, v = camera.project(np.asarray(x, float) * CELL, np.asarray(y, float) * CELL)
        return np.column_stack([u, v])

    def line(a: tuple[float, float], b: tuple[float, float], cells: int) -> np.ndarray:
        """A straight floor line from a to b (cells) as the frame shows it: fixed point."""
        t = np.linspace(0.0, 1.0, steps * cells + 1)
        drawn = _fixed(pixels(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        return drawn.reshape(-1, 1, 2)

    grid = _bgr(palette.PATH)
    lines = [line((r, 0), (r, cols), cols) for r in range(rows + 1)]
    lines += [line((0, c), (rows, c), rows) for c in range(cols + 1)]
    cv2.polylines(image, lines, False, grid, 1, cv2.LINE_AA, _SHIFT)
    for r, c in differing:
        sides = [((r, c), (r, c + 1)), ((r, c + 1), (r + 1, c + 1))]
        sides += [((r + 1, c + 1), (r + 1, c)), ((r + 1, c), (r, c))]
        outline = np.vstack([line(a, b, 1)[:-1] for a, b in sides])
        cv2.polylines(image, [outline], True, _bgr(palette.LOST), 2, cv2.LINE_AA, _SHIFT)
    seen = _bgr(palette.SEEN)
    for u, v, _, _ in points:
        (centre,) = _fixed([[u, v]])
        cv2.circle(image, tuple(centre), 5 << _SHIFT, seen, 1, cv2.LINE_AA, _SHIFT)
        cv2.circle(image, tuple(centre), 1 << _SHIFT, seen, -1, cv2.LINE_AA, _SHIFT)
    for r in range(rows):  # the rows' and columns' numbers, just outside the floor
        (at,) = pixels([r + 0.5], [-0.35])
        _text(image, str(r + 1), (int(at[0]) - 6, int(at[1]) + 4), 0.35)
    for c in range(cols):
        (at,) = pixels([-0.35], [c + 0.5])
        _text(image, str(c + 1), (int(at[0]) - 6, int(at[1]) + 4), 0.35)
    cells = "map cells through the lens (blue)" if camera.lens else "map cells (blue)"
    said = f"{len(points)} points (green), {cells}, {len(differing)} differing (red)"
    _text(image, said, (12, frame.shape[0] - 14), 0.45)
    return image
