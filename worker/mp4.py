"""Is an MP4 file finished? Its top-level boxes must tile the file and include `moov`.

ffmpeg writes `moov` (the index) only when it closes the file; a file still being encoded
has an `mdat` whose boxes do not add up to the file size, or no `moov` yet.
"""

import struct
from pathlib import Path


def is_complete_mp4(path: Path) -> bool:
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            pos, seen_moov = 0, False
            while pos < size:
                f.seek(pos)
                header = f.read(16)
                if len(header) < 8:
                    return False
                box_size, box_type = struct.unpack(">I4s", header[:8])
                if box_size == 1:  # 64-bit size follows the type
                    if len(header) < 16:
                        return False
                    box_size = struct.unpack(">Q", header[8:16])[0]
                elif box_size == 0:  # "to the end of the file": only while still writing
                    return False
                if box_size < 8:
                    return False
                seen_moov |= box_type == b"moov"
                pos += box_size
            return pos == size and seen_moov
    except OSError:
        return False
