"""Reads an MCAP file's records past damage, which mcap's own readers stop at: a chunk that fails its CRC
(or any record that does not parse) is skipped, and reading resumes at the next chunk that passes its CRC.

Each top-level record is framed by its own length, so the frame is trusted only once the record parses;
after a failure the scan looks for the next intact chunk byte by byte.
"""

import mmap
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk, McapRecord, Metadata
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
_FRAME = struct.Struct("<BQ")  # opcode, record length
COMPRESSIONS = ("", "zstd", "lz4")


@dataclass
class Gap:
    """Bytes `start`..`end` could not be read; `cut` when they run to the end of a file that was cut off."""

    start: int
    end: int
    reason: str
    cut: bool = False


def _chunk_records(body: bytes, need_crc: bool = False) -> list[McapRecord]:
    stream = ReadDataStream(BytesIO(body))
    chunk = Chunk.read(stream)
    if stream.count != len(body) or chunk.compression not in COMPRESSIONS:
        raise ValueError("the chunk's fields do not match its record")
    if need_crc and chunk.uncompressed_crc == 0:
        raise ValueError("the chunk has no CRC")
    return breakup_chunk(chunk, validate_crc=True)


def _parse(opcode: int, body: bytes) -> list[McapRecord]:
    """The records one top-level record stands for (a chunk's contents, CRC-checked); raises on damage."""
    if opcode == Opcode.CHUNK:
        return _chunk_records(body)
    if opcode == Opcode.METADATA:
        return [Metadata.read(ReadDataStream(BytesIO(body)))]
    Opcode(opcode)  # ValueError for a byte that is no record type
    return []  # headers, indexes and the summary: nothing a collector log needs


def _next_chunk(mm: mmap.mmap, start: int) -> int | None:
    """Offset of the first chunk at or after `start` that parses and passes its CRC."""
    chunk_opcode = bytes([Opcode.CHUNK])
    pos = mm.find(chunk_opcode, start)
    while pos != -1 and pos + _FRAME.size <= len(mm):
        _, length = _FRAME.unpack_from(mm, pos)
        end = pos + _FRAME.size + length
        if end <= len(mm):
            try:
                _chunk_records(mm[pos + _FRAME.size : end], need_crc=True)
                return pos
            except Exception:  # not a chunk after all: bytes that happen to look like an opcode
                pass
        pos = mm.find(chunk_opcode, pos + 1)
    return None


def scan(path: Path) -> Iterator[McapRecord | Gap]:
    """Every readable record of the data section in file order, a `Gap` where bytes were lost.

    The file must start with MCAP's magic bytes (the caller checks); reading stops at DataEnd, the summary
    after it repeats what the data section holds.
    """
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        pos = len(MAGIC)
        while pos < len(mm):
            opcode, end, error = 0, len(mm) + 1, None
            if pos + _FRAME.size <= len(mm):
                opcode, length = _FRAME.unpack_from(mm, pos)
                end = pos + _FRAME.size + length
            try:
                if end > len(mm):
                    raise EOFError("a record's length runs past the end of the file")
                records = _parse(opcode, mm[pos + _FRAME.size : end])
            except Exception as e:  # CRC, zstd, struct or framing errors: all mean damage here
                error = e
            if error is None:
                yield from records
                if opcode == Opcode.DATA_END:  # the summary follows: only check that the file is whole
                    if mm[-len(MAGIC) :] != MAGIC:
                        yield Gap(end, len(mm), "the summary after the data is cut off", cut=True)
                    return
                pos = end
                continue
            resume = _next_chunk(mm, pos + 1)
            reason = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
            cut = resume is None and end > len(mm)
            yield Gap(pos, len(mm) if resume is None else resume, reason, cut)
            if resume is None:
                return
            pos = resume
