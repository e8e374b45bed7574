"""A worker on another disk writes the artifacts a config names before the run starts."""

from pathlib import Path

from backend import references
from backend.models import MotionUpload


def test_missing_artifact_files_are_written_from_the_database(db, tmp_path):
    with db.session() as s:
        upload = MotionUpload(
            name="m", text="clip text", size=9, num_frames=2, duration=1, loop="none"
        )
        s.add(upload)
        s.flush()
        config = references.resolve(
            s, tmp_path / "api-home", {"motion": "upload:m", "seconds": 3}, "render"
        )
    path = Path(config["motion"])
    assert path.read_text() == "clip text" and config["seconds"] == 3
    path.unlink()
    with db.session() as s:
        references.materialize(s, {"nested": [config]})
    assert path.read_text() == "clip text"
