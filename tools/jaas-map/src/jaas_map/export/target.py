"""Where an export is written: built beside ``--out`` and moved there only when complete (like a store), so a
failed or killed export leaves nothing, or the old data set, at ``--out``."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from advdex_common.errors import InputError
from advdex_common.files import exists_error
from advdex_common.store.location import Location, build_location, publish


@contextmanager
def built_in_place_of(out: str, overwrite: bool, zip_ok: bool) -> Iterator[Location]:
    """The local build location for ``out``; published to ``out`` when the block ends without an exception."""
    target = Location.parse(out)
    if target.fs is not None:
        raise InputError(f"{out}: export writes local directories, not remote URLs")
    if target.kind == "zip" and not zip_ok:
        raise InputError(f"{out}: this format is a directory, not a .zarr.zip")
    if target.exists() and not overwrite:
        raise exists_error(out)
    build = build_location(target)
    try:
        yield build
        publish(build, target, overwrite)
    finally:
        build.remove()
