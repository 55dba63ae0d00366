"""Where a store lives (a local directory, a local ``*.zarr.zip`` or any fsspec URL), and the temporary sibling
plus final rename that make every write atomic."""

from __future__ import annotations

import os
import posixpath
import shutil
import zipfile
from dataclasses import dataclass

import fsspec
import zarr
from zarr.abc.store import Store
from zarr.storage import FsspecStore, LocalStore, ZipStore

from advdex_common.errors import InputError
from advdex_common.files import exists_error, temporary_name

ZIP_SUFFIX = ".zarr.zip"


@dataclass(frozen=True)
class Location:
    """A store URL resolved to ``kind`` "dir" or "zip" (``path`` is a local path) or "fsspec" (a path in ``fs``)."""

    url: str
    kind: str
    path: str
    fs: fsspec.AbstractFileSystem | None = None

    @classmethod
    def parse(cls, url: str | os.PathLike) -> Location:
        url = os.fspath(url)
        local = url.removeprefix("file://")
        if "://" not in local:
            path = os.path.abspath(os.path.expanduser(local))
            return cls(url, "zip" if path.endswith(ZIP_SUFFIX) else "dir", path)
        if url.endswith(ZIP_SUFFIX):
            raise InputError(f"{url}: zip stores must be local files; use a directory store for remote URLs")
        fs, path = fsspec.core.url_to_fs(url)
        return cls(url, "fsspec", path, fs)

    def exists(self) -> bool:
        return self.fs.exists(self.path) if self.fs else os.path.lexists(self.path)

    def sibling(self, tag: str, kind: str | None = None) -> Location:
        """A hidden sibling ``.<name>.<tag>-<pid>-<random>`` in the same folder (same filesystem: renames work)."""
        parent, name = posixpath.split(self.path) if self.fs else os.path.split(self.path)
        path = f"{parent.rstrip('/')}/{temporary_name(name, tag)}"
        return Location(self.fs.unstrip_protocol(path) if self.fs else path, kind or self.kind, path, self.fs)

    def zarr_store(self, read_only: bool) -> Store:
        if self.kind == "zip":
            return ZipStore(self.path, mode="r")
        if self.kind == "dir":
            return LocalStore(self.path, read_only=read_only)
        return FsspecStore.from_url(self.fs.unstrip_protocol(self.path), read_only=read_only)

    def remove(self) -> None:
        """Delete whatever is here; nothing if it is already gone."""
        if self.fs:
            if self.fs.exists(self.path):
                self.fs.rm(self.path, recursive=True)
        elif os.path.isdir(self.path) and not os.path.islink(self.path):
            shutil.rmtree(self.path, ignore_errors=True)
        elif os.path.lexists(self.path):
            os.remove(self.path)


def open_group_readonly(url: str, what: str) -> zarr.Group:
    """The Zarr group at ``url`` opened read-only; InputError when there is none (``what`` names the kind)."""
    location = Location.parse(url)
    if not location.exists():
        raise InputError(f"{url}: no such {what}")
    try:
        return zarr.open_group(location.zarr_store(read_only=True), mode="r")
    except Exception as err:  # zarr raises several types for "not a group"
        raise InputError(f"{url}: not a Zarr group ({type(err).__name__}: {err})") from None


def build_location(target: Location) -> Location:
    """Where a store for ``target`` is built: a sibling directory (zip stores are packed from it at the end)."""
    if not target.fs:
        os.makedirs(os.path.dirname(target.path), exist_ok=True)
    return target.sibling("tmp", kind="fsspec" if target.fs else "dir")


def publish(build: Location, target: Location, overwrite: bool) -> None:
    """Move the finished store at ``build`` to ``target``. An old store at ``target`` (only with ``overwrite``)
    is moved aside first and deleted last, so a failure leaves it in place."""
    if target.exists() and not overwrite:
        raise exists_error(target.url)
    if target.kind == "zip":
        packed = target.sibling("tmp")
        try:
            _pack_zip(build.path, packed.path)
            os.replace(packed.path, target.path)
        finally:
            packed.remove()
        build.remove()
        return
    old = target.sibling("old") if target.exists() else None
    if old:
        _move(target, old)
    try:
        _move(build, target)
    except BaseException:
        if old:
            _move(old, target)
        raise
    if old:
        old.remove()


def _move(src: Location, dst: Location) -> None:
    if not src.fs:
        os.rename(src.path, dst.path)
        return
    # the root zarr.json last: until it arrives there is no group at dst, never a partial one
    files = src.fs.find(src.path)
    root = f"{src.path}/zarr.json"
    rest = [f for f in files if f != root]
    if rest:
        src.fs.mv(rest, [dst.path + f[len(src.path) :] for f in rest])
    if root in files:
        src.fs.mv(root, f"{dst.path}/zarr.json")
    src.remove()


def _pack_zip(directory: str, zip_path: str) -> None:
    """Pack a directory store into a zip (stored, not deflated: the chunks are compressed already)."""
    with zipfile.ZipFile(zip_path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for folder, _, files in os.walk(directory):
            for name in sorted(files):
                path = os.path.join(folder, name)
                zf.write(path, os.path.relpath(path, directory).replace(os.sep, "/"))
