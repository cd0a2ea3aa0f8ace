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
INFO_NODE_FIELD = 2  # infoNode, the XML description, its third


@dataclass(frozen=True)
class Aedat4Layout:
    """Where the parts of an AEDAT4 file lie, in bytes from its start.

    Attributes:
        size: the file's length.
        packets_start: the first packet's header.
        table_position: the data table's start, or -1 (none).
        table_field: where the int64 ``dataTablePosition`` is stored, or None (not stored).
        whole_end: the end of the last whole packet before the table (or the file's end).
    """

    size: int
    packets_start: int
    table_position: int
    table_field: int | None
    whole_end: int

    @property
    def truncated(self) -> bool:
        """The file ends inside a packet, or before the data table its header announces."""
        if self.table_position >= 0:
            return self.table_position > self.size
        return self.whole_end < self.size


class _IOHeader:
    """The fields of the FlatBuffers IOHeader that the checks need, read with bounds checks."""

    def __init__(self, header: bytes) -> None:
        self.header = header
        (self.root,) = struct.unpack_from("<I", header, 0)
        (to_vtable,) = struct.unpack_from("<i", header, self.root)
        self.vtable = self.root - to_vtable
        (self.vtable_size,) = struct.unpack_from("<H", header, self.vtable)

    def field_offset(self, index: int) -> int:
        """Offset of field ``index`` from the table's start; 0 when it is not stored."""
        slot = 4 + 2 * index
        if slot + 2 > self.vtable_size:
            return 0
        return struct.unpack_from("<H", self.header, self.vtable + slot)[0]

    def table_position(self) -> tuple[int, int | None]:
        """``(dataTablePosition, where it is stored in the header or None)``."""
        field = self.field_offset(TABLE_POSITION_FIELD)
        if field == 0:
            return -1, None
        return struct.unpack_from("<q", self.header, self.root + field)[0], self.root + field

    def info_node(self) -> bytes:
        """The XML description's bytes (empty when not stored)."""
        field = self.field_offset(INFO_NODE_FIELD)
        if field == 0:
            return b""
        at = self.root + field
        start = at + struct.unpack_from("<I", self.header, at)[0]
        (length,) = struct.unpack_from("<I", self.header, start)
        text = self.header[start + 4 : start + 4 + length]
        if len(text) != length:
            raise struct.error("the string runs past the header")
        return text


def read_layout(path: PathLike) -> Aedat4Layout:
    """Walk the packet headers of the AEDAT4 file at ``path`` (reads 8 bytes a packet).

    Raises:
        FormatError: the file does not start with the AEDAT4 magic, ends inside its header, or
            its IOHeader is damaged (offsets outside it, a description that is not UTF-8).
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
        try:
            io_header = _IOHeader(header)
            position, field = io_header.table_position()
            io_header.info_node().decode("utf-8")
        except (struct.error, UnicodeDecodeError) as exc:
            # decoders crash the interpreter on some of these (aedat aborts on bad UTF-8)
            raise FormatError(f"{path}: its AEDAT4 IOHeader is damaged ({exc})") from None
        if field is not None:
            field += PREAMBLE + 4
        end = position if 0 <= position <= size else size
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
