"""Opening a scenario folder: :func:`open_scenario` reads it with :class:`~signscene.io.signgapore.reader.Scenario`,
then warns about (or, when strict, refuses) what the reader tolerated: skipped poses, an unreadable
query, frames without a picture, depth or confidence, a rescaled camera matrix, and a camera
convention that puts the floor above the camera."""

from __future__ import annotations

import logging
from pathlib import Path

from signscene.errors import DataError
from signscene.io.signgapore.layout import CameraConvention
from signscene.io.signgapore.reader import Scenario

__all__ = ["open_scenario"]

log = logging.getLogger(__package__)  # warnings name the package, signscene.io.signgapore


def open_scenario(
    root: str | Path,
    *,
    camera_convention: CameraConvention | str = CameraConvention.OPENCV,
    check_gravity: bool = True,
    strict: bool = False,
    bad_poses: str = "raise",
    upright: bool = True,
) -> Scenario:
    """Open a scenario folder, validating its files (frames themselves load lazily).

    Args:
        root: the ``S<n>`` folder.
        camera_convention: camera axes of the stored poses (``"opencv"`` or ``"opengl"``).
        check_gravity: check the convention against depth and warn when it looks wrong.
        strict: raise a DataError instead of warning (a wrong-looking camera convention, a
            malformed ``VQA/query.json``).
        bad_poses: ``"raise"`` or ``"skip"`` rows with invalid poses (see :func:`read_odometry`).
        upright: turn the frames of a recording held on its side upright (from gravity in the
            poses); False reads them as stored.

    Raises:
        DataError: naming the file, line and field at fault.
    """
    scenario = Scenario(root, camera_convention=camera_convention, bad_poses=bad_poses, upright=upright)
    if scenario.skipped_poses:
        log.warning("%s: skipped %d frame(s) with invalid poses", scenario.root, len(scenario.skipped_poses))
    if scenario.query_error is not None:
        if strict:
            raise scenario.query_error
        log.warning(
            "%s: VQA/query.json is unreadable, the scenario opens without its query options (a scene builds "
            "without them; bench needs them and stops on this): %s", scenario.root, scenario.query_error,
        )
    for count, what in (
        (len(scenario.dropped_frames), "pose(s) without a picture left out ("
         + ", ".join(sorted({reason for _, reason in scenario.dropped_frames})) + ")"),
        (scenario.unused_video_frames, "video frame(s) after the last pose unused"),
        (len(scenario.missing_depth), "frame(s) without a depth file kept without depth"),
        (len(scenario.missing_confidence), "frame(s) without a confidence file kept without confidence"),
    ):
        if count:
            log.warning("%s: %d %s", scenario.root, count, what)
    if scenario.turns:
        log.info("%s: held on its side: frames turned %d degrees counter-clockwise to be upright", scenario.root,
                 90 * scenario.turns)
    if scenario.intrinsics_scale != 1.0:
        w, h = scenario.intrinsics_source_size
        log.warning(
            "%s: the camera matrix belongs to %dx%d; scaled by %g to the %dx%d frames",
            scenario.root, w, h, scenario.intrinsics_scale, scenario.intrinsics.width, scenario.intrinsics.height,
        )
    if check_gravity:
        check = scenario.check_gravity()
        if not check.ok:
            other = "opengl" if scenario.camera_convention is CameraConvention.OPENCV else "opencv"
            message = (
                f"the floor seen in depth lies {check.floor_offset_m:+.2f} m above the camera: the poses look "
                f"like {other} camera axes; pass camera_convention='{other}' (CLI: --camera-convention {other})"
            )
            if strict:
                raise DataError(message, path=scenario.root / "odometry.csv")
            log.warning("%s: %s", scenario.root, message)
    return scenario
