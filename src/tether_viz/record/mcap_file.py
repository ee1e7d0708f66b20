"""McapFile: an indexed MCAP file of zstd chunks, the message records packed a struct call each.

mcap's own ``Writer`` builds every message record through half a dozen Python calls, about 3.5 µs a
message; the default run writes 24,000 messages. Here a message is one ``struct.pack`` into the open
chunk, and a chunk is compressed with zstd at level 1 (on these messages 2 % smaller than the level 3
``Writer`` uses, and twice as fast). The file's layout is the one mcap's ``Writer`` gives (MCAP spec,
https://mcap.dev/spec): magic, header; schemas, channels and metadata; chunks, each followed by its
message indexes; data end; the summary (schemas, channels, statistics, chunk indexes, metadata indexes)
and its summary offsets; footer, magic. The data end holds the CRC-32 of everything before it, so that a
reader finds a damaged metadata record too (each chunk has its own). All records but the messages and
message indexes are written by ``mcap.records``. Written to an unbuffered file, every chunk reaches the
OS when it is closed, so a killed writer loses only its open chunk (``tether_viz.record.readback.salvage``
reads the rest). A write the file cannot take (a full disk, a file-size limit) cuts the file back to its last
whole record and raises an OSError naming it, as does every write after it: the file then holds whole records
up to the failure, for ``salvage`` to read.
"""

import contextlib
import struct
import zlib
from collections import defaultdict

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
ZSTD_LEVEL = 1
"""zstd level of the chunks (see above: smaller and faster than level 3 on our messages)."""
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8  # bytes of a message record after its length, before the data


class McapFile:
    """Write an MCAP file to ``stream`` (binary, written in order), closing a chunk every ``chunk_size``
    uncompressed bytes. ``finish()`` writes the summary; the stream stays open."""

    def __init__(self, stream, chunk_size: int, library: str, profile: str = ""):
        self.stream = stream
        self.chunk_size = chunk_size
        self.position = 0  # bytes written to the stream
        self.data_crc = 0  # CRC-32 of the data section so far (MCAP spec: from the magic to the data end)
        self.compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
        self.schemas, self.channels = [], []
        self.chunk_indexes, self.metadata_indexes = [], []
        self.counts = defaultdict(int)  # channel id -> messages
        self.metadata_count = 0
        self.start_time, self.end_time = None, None
        self.failed = None  # the OSError of a write the stream could not take
        self._new_chunk()
        builder = RecordBuilder()
        Header(profile=profile, library=library).write(builder)
        self._write(MAGIC + builder.end())

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self.schemas) + 1, name=name, encoding=encoding, data=data)
        self.schemas.append(schema)
        self._write_record(schema)
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel = Channel(
            id=len(self.channels) + 1, topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata={}
        )
        self.channels.append(channel)
        self._write_record(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict):
        offset = self.position
        length = self._write_record(Metadata(name=name, metadata=data))
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self.metadata_count += 1

    def add_message(self, channel_id: int, log_time: int, data: bytes):
        """A message (log time = publish time, ns) into the open chunk; the chunk is closed when full."""
        self.index[channel_id].append((log_time, self.chunk_bytes))
        self.times.append(log_time)
        record = _MESSAGE.pack(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, 0, log_time, log_time) + data
        self.records.append(record)
        self.chunk_bytes += len(record)
        if self.chunk_bytes >= self.chunk_size:
            self.close_chunk()

    def close_chunk(self):
        """Compress and write the open chunk, then its message indexes (nothing if it is empty)."""
        if not self.records:
            return
        data = b"".join(self.records)
        chunk = Chunk(
            compression="zstd",
            data=self.compressor.compress(data),
            message_start_time=min(self.times),
            message_end_time=max(self.times),
            uncompressed_crc=zlib.crc32(data),
            uncompressed_size=len(data),
        )
        chunk_offset = self.position
        chunk_length = self._write_record(chunk)
        offsets, indexes, length = {}, [], 0
        for channel_id, entries in self.index.items():  # (log time, offset) pairs, each a u64
            flat = [v for entry in entries for v in entry]
            indexes.append(
                struct.pack(
                    f"<BQHI{len(flat)}Q", Opcode.MESSAGE_INDEX, 2 + 4 + 8 * len(flat), channel_id, 8 * len(flat), *flat
                )
            )
            offsets[channel_id] = self.position + length
            length += len(indexes[-1])
            self.counts[channel_id] += len(entries)
        self._write(b"".join(indexes))
        self.chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=chunk_offset,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=length,
                compression=chunk.compression,
                compressed_size=len(chunk.data),
                uncompressed_size=chunk.uncompressed_size,
            )
        )
        self.start_time = min(chunk.message_start_time, self.start_time or chunk.message_start_time)
        self.end_time = max(chunk.message_end_time, self.end_time or 0)
        self._new_chunk()

    def finish(self):
        """Close the open chunk and write the data end, the summary and the footer."""
        self.close_chunk()
        self._write_record(DataEnd(data_section_crc=self.data_crc))
        summary_start = self.position
        builder, offsets = RecordBuilder(), []
        statistics = Statistics(
            message_count=sum(self.counts.values()),
            schema_count=len(self.schemas),
            channel_count=len(self.channels),
            attachment_count=0,
            metadata_count=self.metadata_count,
            chunk_count=len(self.chunk_indexes),
            message_start_time=self.start_time or 0,
            message_end_time=self.end_time or 0,
            channel_message_counts=dict(self.counts),
        )
        for opcode, records in (
            (Opcode.SCHEMA, self.schemas),
            (Opcode.CHANNEL, self.channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self.chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),
            (Opcode.METADATA_INDEX, self.metadata_indexes),
        ):
            start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode, group_start=summary_start + start, group_length=builder.count - start
                )
            )
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start), zlib.crc32(summary)
        )
        builder = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(builder)
        self._write(summary + builder.end() + MAGIC)

    # ----------------------------------------------------------------------------------------------------
    def _new_chunk(self):
        self.records, self.times, self.chunk_bytes = [], [], 0
        self.index = defaultdict(list)  # channel id -> [(log time, offset in the chunk)]

    def _write_record(self, record) -> int:
        """Write one record of mcap.records; return its length in bytes."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        self._write(data)
        return len(data)

    def _write(self, data: bytes):
        if self.failed is not None:
            raise self.failed
        try:
            view = memoryview(data)
            while view:  # an unbuffered write may take less than it is given (the last bytes that fit)
                view = view[self.stream.write(view) :]
        except OSError as err:
            with contextlib.suppress(OSError):
                self.stream.truncate(self.position)
            self.failed = OSError(err.errno, err.strerror, str(getattr(self.stream, "name", "the MCAP stream")))
            raise self.failed from None
        self.position += len(data)
        self.data_crc = zlib.crc32(data, self.data_crc)
