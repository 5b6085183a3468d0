"""File input and output: the only layer (with :mod:`cinav.datasets`) that touches files.

For now: atomic writes, so that an interrupted run never leaves a half-written result file.
"""

from cinav.io.atomic import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable

__all__ = ["atomic_write_bytes", "atomic_write_json", "atomic_write_text", "to_jsonable"]
