"""One validation layer for the files cinav reads and writes.

Reading: :func:`read_bytes` and :func:`read_text` accept only a regular file (not a folder, a
FIFO, a device or a dangling link), bound the size a format can declare, turn every ``OSError``
(permission, symlink loop, a name too long) into a :class:`~cinav.errors.DatasetError` naming
the file, and decode text as UTF-8 with the offending byte named. :func:`open_image` checks an
image's header against a pixel budget *before* any pixel is decoded (a forged BMP header of
60000×60000 must not allocate gigabytes, nor raise Pillow's own ``DecompressionBombError``).

Writing: :func:`check_output` is the preflight every command runs on its outputs before the
work starts: the folder exists and is writable, the path is not a folder, and it is not one of
the command's own inputs.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cinav.errors import ConfigError, DatasetError

__all__ = [
    "MAX_IMAGE_PIXELS",
    "MAX_TEXT_BYTES",
    "check_folder",
    "check_output",
    "check_outputs",
    "check_regular_file",
    "input_files",
    "open_image",
    "read_bytes",
    "read_text",
]

#: The largest image a generic image folder may hold (pixels): 8192 × 8192, well above any
#: camera of the thesis (SR-3000 176×144, EVI-D30 628×242) or of today's place datasets.
MAX_IMAGE_PIXELS = 8192 * 8192

#: The largest text table (poses, listings, intrinsics) read: 256 MiB.
MAX_TEXT_BYTES = 256 << 20


def _describe(p: Path) -> str | None:
    """Why ``p`` is not a regular file, or None if it is one."""
    try:
        st = p.stat()
    except FileNotFoundError:
        if p.is_symlink():
            return f"a dangling link (to {os.readlink(p)})"
        return "missing"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if stat.S_ISDIR(st.st_mode):
        return "a folder"
    if stat.S_ISFIFO(st.st_mode):
        return "a FIFO (named pipe)"
    if not stat.S_ISREG(st.st_mode):
        return "not a regular file"
    return None


def check_regular_file(path: str | os.PathLike[str], *, what: str) -> Path:
    """Return ``path`` as a Path if it is a readable regular file, else raise.

    Raises
    ------
    DatasetError
        Naming the file, ``what`` was expected, and why it is not one (missing, a folder, a
        FIFO, a dangling link, a symlink loop, no permission, a name too long).
    """
    p = Path(path)
    why = _describe(p)
    if why is not None:
        raise DatasetError(f"{p}: {why}; expected {what}")
    return p


def check_folder(path: str | os.PathLike[str], *, what: str) -> Path:
    """Return ``path`` as a Path if it is a folder (a link to one counts), else raise.

    Raises
    ------
    DatasetError
        Naming the folder, ``what`` was expected, and why it is not one (missing, a file, a
        dangling link, a symlink loop, a name too long, no permission).
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        why = "a dangling link" if os.path.islink(p) else "no such folder"
    except OSError as exc:
        why = f"not a usable path ({exc.strerror or exc})"
    else:
        if stat.S_ISDIR(st.st_mode):
            return p
        why = "not a folder"
    raise DatasetError(f"{p}: {why}; expected {what}")


def read_bytes(path: str | os.PathLike[str], *, what: str, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (see :func:`check_regular_file`)."""
    p = check_regular_file(path, what=what)
    try:
        with p.open("rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            if size > max_bytes:
                raise DatasetError(
                    f"{p}: {size} bytes, more than the {max_bytes} that {what} can hold"
                )
            return fh.read(max_bytes + 1)
    except DatasetError:
        raise
    except OSError as exc:
        raise DatasetError(f"{p}: cannot read ({exc.strerror or exc}); expected {what}") from None


def read_text(path: str | os.PathLike[str], *, what: str, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """A regular file's text, decoded as UTF-8 (a BOM is dropped).

    Raises
    ------
    DatasetError
        As :func:`read_bytes`, or naming the first byte that is not UTF-8 and its offset.
    """
    raw = read_bytes(path, what=what, max_bytes=max_bytes)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DatasetError(
            f"{path}: byte 0x{raw[exc.start]:02x} at offset {exc.start} is not UTF-8; "
            f"expected {what} as UTF-8 text"
        ) from None


@contextmanager
def open_image(
    source: str | os.PathLike[str] | Any,
    *,
    what: str,
    max_pixels: int = MAX_IMAGE_PIXELS,
    name: str | None = None,
    formats: Iterable[str] | None = None,
) -> Iterator[Any]:
    """Open an image with Pillow, refusing a header beyond ``max_pixels`` before decoding.

    ``source`` is a path or a binary file object (then ``name`` names it in messages). Pillow
    reads only the header on open; the pixel count is checked before the caller touches the
    pixels. Every Pillow or OS failure while the block runs becomes a
    :class:`~cinav.errors.DatasetError` naming the file.
    """
    from PIL import Image, UnidentifiedImageError

    label = name if name is not None else str(source)
    if isinstance(source, (str, os.PathLike)):
        check_regular_file(source, what=what)
    try:
        with Image.open(source, formats=list(formats) if formats else None) as image:
            width, height = image.size
            if width * height > max_pixels or width <= 0 or height <= 0:
                raise DatasetError(
                    f"{label}: the header declares {width}×{height} pixels, more than the "
                    f"{max_pixels} allowed for {what}"
                )
            yield image
    except DatasetError:
        raise
    except Image.DecompressionBombError as exc:
        raise DatasetError(f"{label}: {exc}; expected {what}") from None
    except FileNotFoundError:
        raise DatasetError(f"{label}: image file missing; expected {what}") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, EOFError) as exc:
        raise DatasetError(f"{label}: cannot read the image ({exc}); expected {what}") from None


def check_output(
    path: str | os.PathLike[str],
    *,
    option: str = "--out",
    inputs: Iterable[str | os.PathLike[str]] = (),
    folder: bool = False,
) -> Path:
    """Check an output path before any work starts; return it.

    A file output must not be a folder, its folder must exist and be writable, and it must
    not be (or, for a folder output, contain or lie inside) one of the command's own
    ``inputs``. A folder output (``folder=True``) may exist; its parent must be writable.

    Raises
    ------
    ConfigError
        Naming ``option`` and the path, with what was expected.
    """
    p = Path(path)
    if str(path) == "":
        raise ConfigError(f"{option}: expected a path, got an empty string")
    try:
        if folder:
            if p.exists() and not p.is_dir():
                raise ConfigError(f"{option} {p}: exists and is not a folder")
            parent = p if p.is_dir() else p.parent
        else:
            if p.is_dir():
                raise ConfigError(f"{option} {p}: is a folder; expected a file path")
            parent = p.parent
        if not parent.is_dir():
            raise ConfigError(f"{option} {p}: the folder {parent} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ConfigError(f"{option} {p}: the folder {parent} is not writable")
        if p.exists() and not p.is_dir() and not os.access(p, os.W_OK):
            raise ConfigError(f"{option} {p}: exists and is not writable")
    except OSError as exc:  # a name too long, a symlink loop
        raise ConfigError(f"{option} {p}: not a usable path ({exc.strerror or exc})") from None
    target = _resolved(p)
    for item in inputs:
        src = _resolved(Path(item))
        if target == src or (folder and (src in target.parents or target in src.parents)):
            raise ConfigError(
                f"{option} {p}: is one of the inputs ({item}); choose another output path"
            )
    return p


#: The most files :func:`input_files` lists under one input folder; a folder beyond it is
#: not a dataset of cinav's (the thesis's walks hold about 2,000 frames per travel).
MAX_INPUT_FILES = 1_000_000


def input_files(*paths: str | os.PathLike[str] | None) -> set[Path]:
    """The files a command reads: each path itself, and every file under a folder path.

    What :func:`check_outputs` compares outputs with, so that an output never replaces one of
    the files of an input dataset. Unreadable entries are skipped (the reader reports them).
    """
    out: set[Path] = set()
    for path in paths:
        if path is None:
            continue
        p = Path(path)
        out.add(_resolved(p))
        try:
            if not p.is_dir():
                continue
        except OSError:
            continue
        for root, _dirs, files in os.walk(p, onerror=lambda exc: None):
            for name in files:
                out.add(_resolved(Path(root) / name))
                if len(out) > MAX_INPUT_FILES:
                    raise DatasetError(
                        f"{p}: more than {MAX_INPUT_FILES} files; expected a dataset folder"
                    )
    return out


def check_outputs(
    outputs: Mapping[str, str | os.PathLike[str] | None],
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
    folders: Iterable[str] = (),
) -> dict[str, Path]:
    """:func:`check_output` for each named output (None: not asked for), and none twice.

    ``outputs`` maps an option (``"--json"``) to its path; the options in ``folders`` are
    folder outputs. Returns the checked paths of the outputs given.

    Raises
    ------
    ConfigError
        Naming the option: see :func:`check_output`, or the same path given for two outputs.
    """
    inputs = list(inputs)
    folder_options = set(folders)
    seen: dict[Path, str] = {}
    checked: dict[str, Path] = {}
    for option, path in outputs.items():
        if path is None:
            continue
        p = check_output(path, option=option, inputs=inputs, folder=option in folder_options)
        r = _resolved(p)
        if r in seen:
            raise ConfigError(f"{option} {p}: also given as {seen[r]}; choose another path")
        seen[r] = option
        checked[option] = p
    return checked


def _resolved(p: Path) -> Path:
    try:
        return p.resolve()
    except (OSError, RuntimeError):
        return p.absolute()
