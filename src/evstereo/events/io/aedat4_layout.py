"""The byte layout of an AEDAT4 file, walked without decoding, to tell a truncated file.

Layout (iniVation's AEDAT 4.0 definition): the line ``#!AER-DAT4.0\\r\\n``; an int32 (little
endian) giving the size of the IOHeader; the IOHeader, a FlatBuffers table (file identifier
``IOHE``) whose fields are ``compression`` (int32), ``dataTablePosition`` (int64, -1 when the
file has no data table) and ``infoNode`` (the XML description); then packets, each an int32
stream id, an int32 payload size and the payload; then, at ``dataTablePosition``, the data
table (an index of the packets) up to the end of the file.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from evstereo.errors import FormatError

from ._common import AEDAT4_MAGIC, PathLike

PREAMBLE = len(AEDAT4_MAGIC) + 2  # the magic and "\r\n"
PACKET_HEADER = 8  # int32 stream id, int32 payload size
TABLE_POSITION_FIELD = 1  # dataTablePosition is the IOHeader's second field


@dataclass(frozen=True)
class Aedat4Layout:
    """Where the parts of an AEDAT4 file lie, in bytes from its start.

    Attributes:
        size: the file's length.
        packets_start: the first packet's header.
        table_position: the data table's start, or -1 (none), or None (header unreadable).
        table_field: where the int64 ``dataTablePosition`` is stored, or None (not stored).
        whole_end: the end of the last whole packet before the table (or the file's end).
    """

    size: int
    packets_start: int
    table_position: int | None
    table_field: int | None
    whole_end: int

    @property
    def truncated(self) -> bool:
        """The file ends inside a packet, or before the data table its header announces."""
        if self.table_position is None:
            return False
        if self.table_position >= 0:
            return self.table_position > self.size
        return self.whole_end < self.size


def _table_position(header: bytes, header_start: int) -> tuple[int | None, int | None]:
    """``(dataTablePosition, its byte offset in the file)`` from the FlatBuffers IOHeader;
    ``(-1, None)`` when the field is left at its default, ``(None, None)`` when the table's
    offsets point outside the header (damaged)."""
    try:
        (root,) = struct.unpack_from("<I", header, 0)
        (to_vtable,) = struct.unpack_from("<i", header, root)
        vtable = root - to_vtable
        (vtable_size,) = struct.unpack_from("<H", header, vtable)
        slot = 4 + 2 * TABLE_POSITION_FIELD
        if slot + 2 > vtable_size:
            return -1, None
        (field,) = struct.unpack_from("<H", header, vtable + slot)
        if field == 0:
            return -1, None
        (position,) = struct.unpack_from("<q", header, root + field)
    except struct.error:
        return None, None
    return position, header_start + root + field


def read_layout(path: PathLike) -> Aedat4Layout:
    """Walk the packet headers of the AEDAT4 file at ``path`` (reads 8 bytes a packet).

    Raises:
        FormatError: the file does not start with the AEDAT4 magic, or ends inside its header.
    """
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        preamble = fh.read(PREAMBLE + 4)
        if not preamble.startswith(AEDAT4_MAGIC):
            raise FormatError(
                f"{path} is not an AEDAT4 file: it does not start with {AEDAT4_MAGIC.decode()!r}"
                f"{' (it is empty)' if size == 0 else ''}"
            )
        if len(preamble) < PREAMBLE + 4:
            raise FormatError(f"{path} is truncated inside its AEDAT4 header ({size} bytes)")
        (header_size,) = struct.unpack_from("<i", preamble, PREAMBLE)
        packets_start = PREAMBLE + 4 + header_size
        if header_size <= 0 or packets_start > size:
            raise FormatError(
                f"{path} is truncated or damaged inside its AEDAT4 header: the header claims "
                f"{header_size} bytes, the file has {size - PREAMBLE - 4} after the preamble"
            )
        header = fh.read(header_size)
        position, field = _table_position(header, PREAMBLE + 4)
        end = position if position is not None and 0 <= position <= size else size
        pos = packets_start
        while pos + PACKET_HEADER <= end:
            fh.seek(pos)
            _, payload = struct.unpack("<ii", fh.read(PACKET_HEADER))
            if payload < 0 or pos + PACKET_HEADER + payload > end:
                break
            pos += PACKET_HEADER + payload
    return Aedat4Layout(
        size=size,
        packets_start=packets_start,
        table_position=position,
        table_field=field,
        whole_end=pos,
    )
