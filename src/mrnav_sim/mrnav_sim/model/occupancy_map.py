"""Occupancy-grid maps as ROS map_server saves them (a YAML file and a PGM image), as rectangle obstacles.

A map YAML (``nav2_map_server`` / ``map_saver_cli`` format)::

    image: lab.pgm            # relative to the YAML file
    resolution: 0.05          # [m] per cell
    origin: [-1.0, -2.0, 0.0] # [m, m, rad] of the lower-left cell's lower-left corner (yaw must be 0)
    negate: 0                 # 1: white is occupied
    occupied_thresh: 0.65     # occupancy above it: occupied
    free_thresh: 0.25         # occupancy below it: free (between the two: unknown)
    mode: trinary             # trinary or scale (thresholded the same here); raw is refused

Each pixel's occupancy is ``(255 - value) / 255`` (``value / 255`` with ``negate: 1``; ``maxval`` of the PGM in
place of 255), as map_server computes it, except that map_saver's unknown grey (205, :data:`UNKNOWN_PIXEL`) stays
unknown; a cell is **blocked** when it is occupied or unknown (a planner must not drive into space nobody has seen). The image's first row is the top of the map (largest y). The blocked cells are
merged into axis-aligned rectangles (runs of a row, stacked while the next row has the same run), which cover
exactly the blocked cells and do not overlap.

Pure numpy, no ROS. Lengths in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from mrnav_sim.model.yaml_file import dump_yaml, load_yaml, number_message, text_number_hint

MAP_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}
REQUIRED_MAP_KEYS = {"image", "resolution", "origin"}
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.25
UNKNOWN_PIXEL = 205
"""The grey map_saver writes for unknown cells (ROS 1 and Nav2 alike). Its occupancy, 50/255 = 0.196, is below Nav2
``map_saver_cli``'s default ``free_thresh`` of 0.25, so map_server reads Nav2's own maps' unknown space as free; here
that pixel value is unknown whatever the thresholds (in a ``negate: 0`` 8-bit image, as map_saver writes them)."""
MAX_RESOLUTION = 1.0
"""[m] the coarsest cell read: a map's resolution is in metres per cell, and SLAM maps have 0.01 to 0.1."""
MAX_CELLS = 25_000_000
"""Largest image (pixels) read: a 5000 x 5000 map, 250 m x 250 m at 5 cm."""


class MapError(ValueError):
    """A map that cannot be used; ``problems`` lists one message per problem."""

    def __init__(self, source: str, problems: list):
        self.source = source
        self.problems = list(problems)
        super().__init__(f"map {source}: " + "; ".join(self.problems))


@dataclass(frozen=True)
class OccupancyMap:
    """A loaded map.

    Attributes
    ----------
    source : str
        The map YAML's path.
    values : (H, W) int8 array
        Per cell, bottom row first (row j is y = origin_y + j resolution): 0 free, 100 occupied, -1 unknown
        (``nav_msgs/OccupancyGrid`` data, row-major from the origin).
    resolution : float
        Cell size [m].
    origin : (float, float)
        Map-frame position [m] of cell (0, 0)'s lower-left corner.
    """

    source: str
    values: np.ndarray
    resolution: float
    origin: tuple

    @property
    def bounds(self) -> tuple:
        """(xmin, ymin, xmax, ymax) [m] of the whole grid."""
        h, w = self.values.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + w * self.resolution, y0 + h * self.resolution)

    @property
    def blocked(self) -> np.ndarray:
        """(H, W) bool, bottom row first: occupied or unknown."""
        return self.values != 0

    def value_at(self, x: float, y: float) -> Optional[int]:
        """The cell value (0 free, 100 occupied, -1 unknown) at the map-frame point (x, y) [m]; None outside the map."""
        c = int(math.floor((x - self.origin[0]) / self.resolution))
        j = int(math.floor((y - self.origin[1]) / self.resolution))
        if 0 <= j < self.values.shape[0] and 0 <= c < self.values.shape[1]:
            return int(self.values[j, c])
        return None

    def block_cells(self, block: float) -> int:
        """Cells per side of the blocks of about ``block`` [m] (the most whole cells that fit, at least 1)."""
        return max(1, int(math.floor(block / self.resolution + 1e-9)))

    def rectangles(self, block: float = 0.0) -> list:
        """The blocked cells as rectangles ``((xmin, ymin), (xmax, ymax))`` [m], disjoint.

        ``block`` [m]: the cells are first taken in square blocks of :meth:`block_cells` cells a side (from the
        origin), a block blocked when any of its cells is: the rectangles then cover every blocked cell and reach
        at most a block less one cell beyond them (never beyond the map's edge). A SLAM map's ragged walls and
        speckle cost one rectangle each at the map's own resolution (819 for a 20 m x 15 m map at 5 cm, 117 in
        blocks of 10 cm), and the planner's time grows with them. 0: every cell as it is, exactly.
        """
        k = self.block_cells(block) if block > 0 else 1
        mask = self.blocked
        if k > 1:
            h, w = mask.shape
            padded = np.zeros((-(-h // k) * k, -(-w // k) * k), dtype=bool)
            padded[:h, :w] = mask
            mask = padded.reshape(padded.shape[0] // k, k, padded.shape[1] // k, k).any(axis=(1, 3))
        x0, y0 = self.origin
        r = self.resolution * k
        x_end, y_end = self.bounds[2:]

        def at(origin: float, cells: int, end: float) -> float:  # rounded to 1 nm: 2.3, not 2.3000000000000003
            return round(min(origin + cells * r, end), 9)

        return [((at(x0, c0, x_end), at(y0, j0, y_end)), (at(x0, c1, x_end), at(y0, j1, y_end)))
                for j0, j1, c0, c1 in cell_rectangles(mask)]


def cell_rectangles(mask: np.ndarray) -> list:
    """``mask`` (H, W) bool as rectangles of cells ``(row0, row1, col0, col1)`` (half-open: rows row0..row1-1,
    columns col0..col1-1): each row's runs of True, a run stacked onto the rectangle below while that one has the
    very same columns. Disjoint, and their union is ``mask``."""
    mask = np.asarray(mask, dtype=bool)
    out = []
    open_runs: dict = {}  # (col0, col1) -> first row of the rectangle still growing
    for j in range(mask.shape[0]):
        row = np.concatenate([[False], mask[j], [False]])
        edges = np.flatnonzero(row[1:] != row[:-1])
        runs = set(zip(edges[0::2].tolist(), edges[1::2].tolist()))
        for run in list(open_runs):
            if run not in runs:
                out.append((open_runs.pop(run), j) + run)
        for run in runs:
            open_runs.setdefault(run, j)
    out.extend((j0, mask.shape[0]) + run for run, j0 in open_runs.items())
    return sorted(out)


def read_pgm(path: Path) -> tuple:
    """(pixels (H, W) int array, maxval) of a binary (P5) or plain (P2) PGM image.

    Raises
    ------
    ValueError
        For any other format (PNG and others are named) or a malformed file.
    """
    data = Path(path).read_bytes()
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        kind = "PNG" if data[:8] == b"\x89PNG\r\n\x1a\n" else "JPEG" if data[:2] == b"\xff\xd8" else None
        raise ValueError(f"{path}: {kind + ' image: ' if kind else ''}only PGM images (P5 or P2, as map_saver writes "
                         f"them) are read; convert it, e.g. with ImageMagick `convert map.png map.pgm` or with "
                         f"Pillow `python3 -c \"from PIL import Image; Image.open('map.png').convert('L')"
                         f".save('map.pgm')\"`")
    fields, pos = [], 2
    while len(fields) < 3:  # width, height, maxval, with comments and any whitespace between
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            while pos < len(data) and data[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and data[pos:pos + 1].isdigit():
            pos += 1
        if start == pos:
            raise ValueError(f"{path}: malformed PGM header")
        fields.append(int(data[start:pos]))
    width, height, maxval = fields
    if width < 1 or height < 1 or not 0 < maxval < 65536:
        raise ValueError(f"{path}: PGM header gives {width} x {height} pixels, maxval {maxval}")
    if width * height > MAX_CELLS:
        raise ValueError(f"{path}: {width} x {height} pixels, more than {MAX_CELLS} (downsample the map)")
    if magic == b"P5":
        pos += 1  # the single whitespace after maxval
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        need = width * height * dtype.itemsize
        if len(data) - pos < need:
            raise ValueError(f"{path}: PGM data is cut short ({len(data) - pos} of {need} bytes)")
        pixels = np.frombuffer(data, dtype=dtype, count=width * height, offset=pos).astype(np.int64)
    else:
        values = data[pos:].split()
        if len(values) < width * height:
            raise ValueError(f"{path}: PGM data is cut short ({len(values)} of {width * height} values)")
        values = values[:width * height]
        bad = next((k for k, token in enumerate(values) if not token.isdigit() or len(token) > 18), None)
        if bad is not None:  # (a sign, a dot, a letter; or too many digits for a number)
            row, col = divmod(bad, width)
            raise ValueError(f"{path}: PGM value {bad + 1} (image row {row + 1}, column {col + 1}) is "
                             f"{values[bad].decode('latin-1')!r}, not a whole number from 0 to {maxval}")
        pixels = np.array([int(v) for v in values], dtype=np.int64)
    if magic == b"P5" and data[pos + need:].strip():  # (a line end after the pixels is no harm)
        raise ValueError(f"{path}: {len(data) - pos - need} byte(s) after the {width} x {height} pixels the header "
                         f"gives (a wrong size in the header, or a damaged file)")
    if pixels.size and int(pixels.max()) > maxval:
        k = int(np.argmax(pixels > maxval))
        row, col = divmod(k, width)
        raise ValueError(f"{path}: PGM value {int(pixels[k])} at image row {row + 1}, column {col + 1} is above the "
                         f"header's maxval {maxval}")
    return pixels.reshape(height, width), maxval


def map_files(source: Any) -> tuple[Path, Path]:
    """(The map YAML ``source``, the image it names), as paths; the YAML must be a readable map."""
    source = Path(source)
    image = load_yaml(source.read_text(encoding="utf-8"))["image"]
    return source, Path(image) if Path(image).is_absolute() else source.parent / image


def copy_map(source: Any, folder: Path) -> Path:
    """Copy the map YAML ``source`` and its image into ``folder`` as ``map.yaml`` and ``map.pgm`` (fixed names: a
    run folder's ``--overwrite`` clears them); returns the new YAML's path. For a run folder that reads without
    the original map files."""
    source, folder = Path(source), Path(folder)
    doc = load_yaml(source.read_text(encoding="utf-8"))
    pixels = map_files(source)[1].read_bytes()
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "map.pgm").write_bytes(pixels)
    target = folder / "map.yaml"
    target.write_text(dump_yaml({**doc, "image": "map.pgm"}, sort_keys=False), encoding="utf-8")
    return target


def _number(doc: dict, key: str, problems: list, default: Optional[float] = None) -> Optional[float]:
    value = doc.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        problems.append(f"{key}: {number_message(value, 'a number')}")
        return None
    return float(value)


def load_map(path: Any) -> OccupancyMap:
    """Read a map YAML and its image.

    Raises
    ------
    MapError
        Listing every problem (missing or unknown keys, bad values, a rotated origin, an unreadable image).
    """
    path = Path(path)
    source = str(path)
    try:
        doc = load_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise MapError(source, [f"cannot be read: {exc.strerror or exc}"]) from None
    except yaml.YAMLError as exc:
        raise MapError(source, [f"malformed YAML: {getattr(exc, 'problem', None) or exc}"]) from None
    if not isinstance(doc, dict):
        raise MapError(source, ["must be a mapping of image, resolution, origin, ... (a map_server map YAML)"])
    problems = [f"{k}: unknown key (known: {', '.join(sorted(MAP_KEYS))})" for k in sorted(set(doc) - MAP_KEYS)]
    problems += [f"{k}: required" for k in sorted(REQUIRED_MAP_KEYS - set(doc))]
    resolution = _number(doc, "resolution", problems) if "resolution" in doc else None
    if resolution is not None and resolution <= 0:
        problems.append(f"resolution: must be > 0 m, got {resolution:g}")
    elif resolution is not None and resolution > MAX_RESOLUTION:
        problems.append(f"resolution: {resolution:g} m per cell is more than {MAX_RESOLUTION:g} m (it is in metres per "
                        f"cell, usually 0.01 to 0.1: centimetres given for metres?)")
    origin = doc.get("origin")
    if "origin" in doc:
        if (not isinstance(origin, list) or len(origin) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in origin)):
            hints = [f"[{i}] {text_number_hint(v)}" for i, v in enumerate(origin) if text_number_hint(v)] \
                if isinstance(origin, list) else []
            problems.append(f"origin: must be three numbers [x, y, yaw] in m, m, rad, got {origin!r}"
                            + (f" ({'; '.join(hints)})" if hints else ""))
            origin = None
        elif not all(math.isfinite(float(v)) for v in origin):
            problems.append(f"origin: must be finite numbers [x, y, yaw], got {[float(v) for v in origin]}")
            origin = None
        elif not abs(float(origin[2])) <= 1e-9:
            problems.append(f"origin: yaw {origin[2]!r} rad: only maps with yaw 0 are supported (re-save it unrotated)")
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        problems.append(f"negate: must be 0 or 1, got {negate!r}")
    occupied = _number(doc, "occupied_thresh", problems, DEFAULT_OCCUPIED_THRESH)
    free = _number(doc, "free_thresh", problems, DEFAULT_FREE_THRESH)
    if occupied is not None and free is not None and not 0.0 <= free <= occupied <= 1.0:
        problems.append(f"free_thresh {free:g} and occupied_thresh {occupied:g}: 0 <= free_thresh <= "
                        f"occupied_thresh <= 1 required")
    mode = doc.get("mode", "trinary")
    if mode not in ("trinary", "scale"):
        problems.append(f"mode: {mode!r}: trinary or scale (raw images are not thresholded maps)")
    pixels = None
    image = doc.get("image")
    if "image" in doc:
        if not isinstance(image, str) or not image:
            problems.append(f"image: must be a file name, got {image!r}")
        else:
            image_path = Path(image) if Path(image).is_absolute() else path.parent / image
            try:
                pixels, maxval = read_pgm(image_path)
            except FileNotFoundError:
                problems.append(f"image: {image_path}: file not found")
            except (OSError, ValueError) as exc:
                problems.append(f"image: {exc}")
    if problems:
        raise MapError(source, problems)
    occupancy = (pixels if negate else maxval - pixels) / float(maxval)
    values = np.full(pixels.shape, -1, dtype=np.int8)
    values[occupancy > occupied] = 100
    values[occupancy < free] = 0
    if not negate and maxval == 255:  # map_saver's unknown grey stays unknown (see UNKNOWN_PIXEL)
        values[pixels == UNKNOWN_PIXEL] = -1
    return OccupancyMap(source=source, values=values[::-1].copy(), resolution=resolution,
                        origin=(float(origin[0]), float(origin[1])))
