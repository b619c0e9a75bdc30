"""Per-frame files of one stream (images, depth, confidence): a folder, or a zip archive read in place.

The authors' release ships ``depth.zip`` and ``confidence.zip`` beside (or instead of) the
``depth/`` and ``confidence/`` folders; their loader unpacks them. :class:`FrameFiles` reads the
members straight from the archive instead, so nothing is written to disk. Members are found by
name, in any folder inside the archive (``depth/000012.png`` or ``000012.png``), by the frame
number of their stem (zero-padded or not).
"""

from __future__ import annotations

import threading
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from signscene.errors import DataError

__all__ = ["FrameFile", "FrameFiles"]


@dataclass(frozen=True, slots=True)
class FrameFile:
    """One frame's file: ``path`` names it (``.../depth.zip/depth/000012.png`` for a member);
    ``data`` is its content when it comes from an archive, None when ``path`` is a plain file."""

    path: Path
    data: bytes | None


class FrameFiles:
    """The files of one stream by frame number, from a folder or a zip archive.

    Use :meth:`find`. Thread-safe; picklable (the archive is reopened where it is unpickled).

    Attributes:
        name: the stream (``"depth"``).
        location: the folder or the archive.
        frame_ids: sorted frame numbers that have a file.
    """

    def __init__(self, name: str, location: Path, members: dict[int, str], *, archive: bool) -> None:
        self.name = name
        self.location = location
        self.archive = archive
        self._members = members
        self.frame_ids = sorted(members)
        self._zip: zipfile.ZipFile | None = None
        self._lock = threading.Lock()

    @classmethod
    def find(cls, root: Path, name: str, suffixes: tuple[str, ...]) -> FrameFiles | None:
        """The ``name/`` folder of ``root``, else ``name.zip``; None when neither exists.

        An empty folder (the app's "no depth" mode leaves ``depth/`` empty) counts as absent.

        Raises:
            DataError: an archive that cannot be read, or one folder or archive holding two
                files for the same frame.
        """
        folder = root / name
        archive = root / f"{name}.zip"
        if folder.is_dir():
            names = [p.name for p in folder.iterdir() if p.is_file()]
            files = cls(name, folder, _by_frame(names, suffixes, location=folder), archive=False)
        elif archive.is_file():
            try:
                with zipfile.ZipFile(archive) as zf:
                    names = [i.filename for i in zf.infolist() if not i.is_dir()]
            except (zipfile.BadZipFile, OSError) as exc:
                raise DataError(f"cannot read zip archive ({exc})", path=archive) from exc
            files = cls(name, archive, _by_frame(names, suffixes, location=archive), archive=True)
        else:
            return None
        return files if files.frame_ids else None

    def __contains__(self, frame_id: int) -> bool:
        return int(frame_id) in self._members

    def __len__(self) -> int:
        return len(self._members)

    def path_of(self, frame_id: int) -> Path:
        """The name of a frame's file, for messages (inside the archive for a member)."""
        return self.location / self._members[int(frame_id)]

    def get(self, frame_id: int) -> FrameFile:
        """A frame's file (its content read now when it is an archive member)."""
        member = self._members[int(frame_id)]
        path = self.location / member
        if not self.archive:
            return FrameFile(path, None)
        with self._lock:
            try:
                if self._zip is None:
                    self._zip = zipfile.ZipFile(self.location)
                data = self._zip.read(member)
            except (zipfile.BadZipFile, OSError, KeyError) as exc:
                raise DataError(f"cannot read archive member ({exc})", path=path) from exc
        return FrameFile(path, data)

    def close(self) -> None:
        with self._lock:
            if self._zip is not None:
                self._zip.close()
                self._zip = None

    def __getstate__(self) -> dict[str, object]:
        return {"name": self.name, "location": self.location, "members": self._members, "archive": self.archive}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__init__(state["name"], state["location"], state["members"], archive=state["archive"])  # type: ignore[misc, arg-type]


def _by_frame(names: list[str], suffixes: tuple[str, ...], *, location: Path) -> dict[int, str]:
    members: dict[int, str] = {}
    for name in names:
        p = PurePosixPath(name)
        if p.name.startswith(".") or "__MACOSX" in p.parts or p.suffix.lower() not in suffixes or not p.stem.isdigit():
            continue
        frame = int(p.stem)
        if frame in members:
            raise DataError(f"two files for frame {frame}: {members[frame]} and {name}", path=location)
        members[frame] = name
    return members
