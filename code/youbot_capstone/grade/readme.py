"""README text and the numbers in it: does it name the controller, the gains, the cube's poses the CSV shows?

``readme_text`` reads README.txt / .md as text, a README.pdf through pypdf (the ``grade`` extra:
``pip install "youbot-capstone[grade]"``; without it the item says so) and a README.docx from its
``word/document.xml``.  Everything is bounded: a README is read up to ``MAX_README_BYTES``, its text
up to ``MAX_README_CHARS`` and ``MAX_PDF_PAGES`` pages, and at most ``MAX_NUMBERS`` numbers are
taken from it (a README is a page or two; a submission is untrusted).  ``mostly_words`` says whether
the text is prose a rule can read (a PDF with custom-encoded fonts gives symbols, not words): if not,
the item asks for a reading by hand and judges nothing.

``numbers`` finds each number in order: ``1``, ``-1.5708``, ``1e-3``; angles as multiples of π
(``pi/4``, ``-np.pi/2``, ``3*pi/4``, ``math.pi``, ``π/2``; the word "PI" alone, the controller, is
not π) or in degrees (``90°``, ``-90 deg``, ``45 degrees``).  Words other than axis labels and units
(``x``, ``y``, ``theta``, ``m``, ``rad`` ...) split the numbers into groups, and a closing ``)``
ends a group too, so ``find_pose`` never stitches a pose triple from two poses (the initial θ and the
goal's x, y).  A pose is three consecutive numbers of one group (x, y, θ), or 16 (or 12: the top three
rows) numbers of one group forming a rigid transform T_sc whose position and yaw are read off.

A README pose matches the CSV's within what Scene 6 itself accepts: for the start, the offset at
which the cube still lies between the open fingers (``README_START``: 10 mm along the closing axis,
25 mm along the fingers' width, whichever way the cube is met); for the goal, the put-down rule
(``README_GOAL``, 20 mm); the yaw within 10° modulo 90° (the cube looks the same turned a quarter turn).
"""

from __future__ import annotations

import io
import math
import re
import zipfile
from pathlib import Path

import numpy as np

from ..check import SCENE6_LIMITS, wrap_quarter_turn
from ..youbot import CUBE_SIZE
from .tables import read_bytes

__all__ = ["readme_text", "numbers", "find_pose", "mentions_controller", "mostly_words", "ReadmeText",
           "README_START", "README_GOAL", "README_POSITION", "README_YAW"]

#: [m] README start pose vs the CSV's grasp: the offset Scene 6 accepts with the cube between the fingers
README_START = math.hypot(SCENE6_LIMITS["between_fingers_y"].value - CUBE_SIZE / 2,
                          SCENE6_LIMITS["between_fingers_x"].value)
README_GOAL = SCENE6_LIMITS["put_down_position"].value  # [m] README goal vs the CSV's put-down: Scene 6's rule
README_POSITION = README_GOAL  # [m] the stricter of the two, for callers that use one figure
README_YAW = SCENE6_LIMITS["put_down_yaw"].value  # [rad] modulo 90°
MAX_README_BYTES = 20 * 2**20  # [bytes] larger READMEs are not read
MAX_README_CHARS = 200_000  # text beyond this is not looked at (a README is a few thousand characters)
MAX_PDF_PAGES = 40
MAX_NUMBERS = 5_000
WORDS_SHARE = 0.6  # at least this share of the text's tokens are words: prose, not symbols

_LABELS = {"x", "y", "z", "theta", "θ", "phi", "φ", "yaw", "m", "rad", "rads", "radians", "radian", "deg", "degree",
           "degrees", "meter", "meters", "metre", "metres", "cm", "mm", "pi", "np", "math", "numpy", "e", "t",
           "and", "at", "in", "of", "is", "="}
_POSE_START = re.compile(r"x(_?[a-z0-9]{0,8})?$")
_AXIS_LABEL = re.compile(r"(y|z|theta|θ|phi|φ|yaw|psi|th)(_?[a-z0-9]{0,8})?$")
_TOKEN = re.compile(
    r"(?P<num>[-+−]?\s?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    r"|(?P<word>[A-Za-zθφπ_]+(?:\.[A-Za-z_]+)?)"
    r"|(?P<op>[*/()\[\]°;:,=\n-])"
)


class ReadmeText(str):  # noqa: SLOT000 - a str with one attribute
    """The README's text; ``problem`` says why there is none ("" when it was read)."""

    problem: str = ""


def _with_problem(text: str, problem: str) -> ReadmeText:
    t = ReadmeText(text)
    t.problem = problem
    return t


def _pdf_text(data: bytes) -> ReadmeText:
    try:
        import pypdf
    except ImportError:
        return _with_problem("", "a PDF needs pypdf to be read: install the grade extra "
                                 "(pip install \"youbot-capstone[grade]\")")
    import logging

    logging.getLogger("pypdf").setLevel(logging.ERROR)  # a student's odd PDF is not our warning to print
    try:
        reader = pypdf.PdfReader(io.BytesIO(data), strict=False)
        if reader.is_encrypted:
            return _with_problem("", "an encrypted PDF")
        parts: list[str] = []
        size = 0
        for page in reader.pages[:MAX_PDF_PAGES]:
            text = page.extract_text() or ""
            parts.append(text)
            size += len(text)
            if size > MAX_README_CHARS:
                break
        return ReadmeText("\n".join(parts)[:MAX_README_CHARS])
    except Exception as exc:  # noqa: BLE001 - pypdf raises many kinds on a broken PDF: each is "unreadable"
        return _with_problem("", f"not a readable PDF ({type(exc).__name__})")


def _docx_text(data: bytes) -> ReadmeText:
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            info = zf.getinfo("word/document.xml")
            if info.file_size > MAX_README_BYTES:
                return _with_problem("", "a .docx too large to read")
            with zf.open(info) as f:
                xml = f.read(MAX_README_BYTES + 1).decode("utf-8", errors="replace")
    except (zipfile.BadZipFile, KeyError, OSError, RuntimeError, ValueError, EOFError):
        return _with_problem("", "not a readable .docx")
    xml = re.sub(r"</w:p>", "\n", xml)
    return ReadmeText(re.sub(r"<[^<>]{0,2000}>", "", xml)[:MAX_README_CHARS])


def readme_text(path: str | Path) -> ReadmeText:
    """The README's text ("" with a ``problem`` when none could be read).

    Example Input: ``readme_text("results/newTask/README.txt")``
    Output: the file's text
    """
    p = Path(path)
    try:
        data = read_bytes(p, MAX_README_BYTES)
    except OSError as exc:
        return _with_problem("", f"cannot read it ({exc.strerror or exc})")
    if data.startswith(b"%PDF") or p.suffix.lower() == ".pdf":
        return _pdf_text(data)
    if data.startswith(b"PK") and p.suffix.lower() in (".docx", ".odt", ""):
        return _docx_text(data)
    if b"\x00" in data[:4096]:
        return _with_problem("", "a binary file, not text")
    return ReadmeText(data[: 4 * MAX_README_CHARS].decode("utf-8", errors="replace")[:MAX_README_CHARS])


def mostly_words(text: str) -> bool:
    """Whether ``text`` is prose: at least 20 letters, and ``WORDS_SHARE`` of its tokens words or numbers."""
    tokens = text.split()[:20_000]
    if sum(ch.isalpha() for ch in text[:MAX_README_CHARS]) < 20 or not tokens:
        return False
    wordy = sum(1 for tok in tokens if _wordy(tok))
    return wordy >= WORDS_SHARE * len(tokens)


#: What may stand inside a word of a README beside letters and digits: ``youbot-capstone``, ``X_err``,
#: ``Kp=1.5``, ``FF+PI``, ``results/best/README.txt``, ``0.6rad``, ``it's``, ``34.38°``.
_JOINERS = frozenset("-_/.=+*:'’,°^%()[]{}<>~#&|\\")


def _wordy(token: str) -> bool:
    """Whether ``token`` reads as a word, a number, a name or a path (any script's letters): at least one
    letter or digit, and nothing but letters, digits and the joiners a text uses.  Symbols, box
    characters, replacement characters and control bytes (a binary file read as text) are not."""
    return any(ch.isalnum() for ch in token) and all(ch.isalnum() or ch in _JOINERS for ch in token)


def numbers(text: str) -> list[tuple[float, bool, int, int]]:
    """Each number in ``text`` in order: (value, is_angle, word group, bracket group); angles in radians.

    Example Input: ``numbers("cube at (0, -1, -pi/2); then 90°")``
    Output: ``[(0.0, False, 1, 1), (-1.0, False, 1, 1), (-1.5708, True, 1, 1), (1.5708, True, 2, 3)]``
    """
    out: list[list] = []
    wg = pg = 0
    prev = ""
    for m in _TOKEN.finditer(text[:MAX_README_CHARS]):
        if len(out) >= MAX_NUMBERS:
            break
        kind = m.lastgroup or ""
        tok = m.group(kind)
        if kind == "num":
            try:
                v = float(tok.replace("−", "-").replace(" ", ""))
            except ValueError:
                continue
            if prev == "div" and out:
                if v != 0:
                    out[-1][0] /= abs(v)
                prev = "divisor"
                continue
            out.append([v, False, wg, pg])
            prev = "num"
        elif kind == "word":
            low = tok.lower()
            if tok in ("pi", "Pi", "π") or low in ("np.pi", "math.pi", "numpy.pi") or (tok == "PI" and (
                    (prev in ("times", "num") and out) or re.match(r"\s*/\s*\d", text[m.end(): m.end() + 8]))):
                if prev in ("times", "num") and out:
                    out[-1][0] *= math.pi
                else:
                    out.append([-math.pi if _minus_before(text, m.start()) else math.pi, True, wg, pg])
                out[-1][1] = True
                prev = "pi"
            elif low in ("deg", "degree", "degrees") and prev in ("num", "pi", "divisor") and out:
                out[-1][0] = math.radians(out[-1][0])
                out[-1][1] = True
                prev = "deg"
            elif _POSE_START.match(low):
                pg += 1  # x (x0, x_goal, xf ...) starts a pose
                prev = "label"
            elif low in _LABELS or len(low) < 2 or _AXIS_LABEL.match(low) or low.startswith(("t_", "tsc")):
                prev = "label"
            else:
                wg += 1
                pg += 1
                prev = "word"
        elif tok == "°" and prev in ("num", "pi", "divisor") and out:
            out[-1][0] = math.radians(out[-1][0])
            out[-1][1] = True
            prev = "deg"
        elif tok == "/" and prev in ("num", "pi") and out:
            prev = "div"
        elif tok == "*":
            prev = "times"
        elif tok in (")", ";"):
            pg += 1
            prev = "close"
        else:
            prev = "op"
    kept: list[tuple[float, bool, int, int]] = []
    shift = 0
    for v, a, w, p in out:  # a number beyond any pose (1e400, 1e9·π) is dropped and splits its group
        if not (math.isfinite(v) and abs(v) <= 1e6):
            shift += 1
            continue
        kept.append((float(v), bool(a), w + shift, p + shift))
    return kept


def _minus_before(text: str, at: int) -> bool:
    return text[max(0, at - 4): at].rstrip().endswith(("-", "−"))


def _matrix_pose(vals: list[float]) -> tuple[float, float, float] | None:
    T = np.eye(4)
    T[: len(vals) // 4] = np.array(vals, dtype=float).reshape(-1, 4)
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-3) or not np.allclose(R.T @ R, np.eye(3), atol=2e-2):
        return None
    return float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0])


def find_pose(nums: list[tuple], pose: tuple[float, float, float], tolerance: float = README_GOAL) -> dict | None:
    """Where the README names ``pose`` (x, y, θ): the first matching triple or matrix of one group, or None.

    Returns ``{"as": "(x, y, θ)" | "T_sc", "values": [...], "distance_m", "yaw_rad"}``.

    Example Input: ``find_pose(numbers("initial (1.000, 0.000, 0.000)"), (1.0, 0.0, 0.0))``
    Output: ``{"as": "(x, y, θ)", "values": [1.0, 0.0, 0.0], "distance_m": 0.0, "yaw_rad": 0.0}``
    """
    nums = [(n + (0, 0))[:4] for n in nums]  # (value, angle) pairs are accepted too (one group)
    vals = [n[0] for n in nums]
    for i in range(len(vals) - 2):
        x, y, th = vals[i : i + 3]
        if nums[i][1] or nums[i + 1][1] or len({(n[2], n[3]) for n in nums[i : i + 3]}) != 1:
            continue
        d = math.hypot(x - pose[0], y - pose[1])
        yaw = wrap_quarter_turn(th - pose[2])
        if d <= tolerance and yaw <= README_YAW:
            return {"as": "(x, y, θ)", "values": [x, y, th], "distance_m": d, "yaw_rad": yaw}
    for size in (16, 12):
        for i in range(len(vals) - size + 1):
            if nums[i][2] != nums[i + size - 1][2]:
                continue
            got = _matrix_pose(vals[i : i + size])
            if got is None:
                continue
            d = math.hypot(got[0] - pose[0], got[1] - pose[1])
            yaw = wrap_quarter_turn(got[2] - pose[2])
            if d <= tolerance and yaw <= README_YAW:
                return {"as": "T_sc", "values": list(got), "distance_m": d, "yaw_rad": yaw}
    return None


_CONTROLLER = re.compile(r"feed[- ]?forward|\bFF\b|\bPI\b|\bP\b|\bPID\b|proportional|integral|controller",
                         re.IGNORECASE)
_GAINS = re.compile(r"\bK_?\{?[pi]\}?\b|\bK[pi]\s*=|gains?\b", re.IGNORECASE)


def mentions_controller(text: str) -> tuple[bool, bool]:
    """(names a controller type, names gains) — what the page asks every results README for."""
    t = text[:MAX_README_CHARS]
    return bool(_CONTROLLER.search(t)), bool(_GAINS.search(t))
