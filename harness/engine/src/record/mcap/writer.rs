//! The MCAP container, written by hand around in-memory chunks.
//!
//! [`McapWriter`] lays out a file as the [MCAP spec](https://mcap.dev/spec) says, with the
//! records the sink needs and no others:
//!
//! - the magic, a Header, then the data section: what [`McapWriter::attachment`] and
//!   [`McapWriter::metadata`] write (outside chunks), and zstd Chunks holding the Schema and
//!   Channel records (in the chunk where the channel is first used, its schema just before it
//!   if no earlier chunk holds it) and the Message records; after each chunk, one MessageIndex
//!   per channel with messages in it; DataEnd with the CRC of every byte before it;
//! - the summary section: every Schema and Channel again, Statistics, a ChunkIndex per chunk,
//!   the AttachmentIndex and MetadataIndex records, one SummaryOffset per group, and the Footer
//!   with the CRC of the summary section and the footer's first fields; the magic.
//!
//! Why not the `mcap` crate's writer: it streams every record into zstd as it comes, about
//! seven small writes per message (opcode, length, header fields, data), each one a
//! `ZSTD_compressStream2` call and two CRC updates; that made a recorded trial cost over 3x
//! the unrecorded one (issue 16). Here a message is appended to a plain `Vec<u8>`, and a full
//! chunk is compressed in one call of zstd's bulk API (level 1, no worker threads, so a run's
//! file is byte for byte the same on every machine) and hashed once with `crc32fast`.
//!
//! Everything that can be refused is checked before a byte is buffered; writes to the
//! underlying writer happen only when a chunk is full, for the attachment and metadata, and in
//! [`McapWriter::finish`]. After one of those writes fails, every later call fails too and
//! nothing more is written (the file is truncated: only that can make it unreadable).

use std::io::Write;

use hilbench_core::record::RecordError;

/// MCAP's magic, at the start and the end of the file.
pub(super) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// The chunks' uncompressed size, 128 KiB: a chunk is closed once its records reach it (the
/// `mcap` crate's default is 1 MiB). Measured on a recorded 15 s servo trial (1.9 MB of
/// records): 64 KiB, 128 KiB, 256 KiB, 1 MiB and 4 MiB chunks gave files of 776, 769, 784, 783
/// and 782 kB, and the recorded process took 10.0, 11.1, 10.9, 15.1 and 13.6 ms of CPU (`perf
/// stat` task-clock, means of 21 runs on a loaded machine; the unrecorded one about 4 ms) with
/// 451, 435, 495, 945 and 1052 page faults. A chunk of just over 128 KiB gets zstd's level-1
/// parameters for inputs up to 256 KB (`clevels.h`): a minimum match of 6 bytes, where inputs
/// over 256 KB get 7, which suits these small records (so does a 64 KiB chunk, but it
/// compresses less of the history at once); the chunk, its compressed copy and zstd's tables
/// stay small (no 2 MB more faulted in, as at 1 MiB), and readers decompress less to reach one
/// message. The price: a trial has ~15 chunks, each with a chunk index in the summary and a
/// message index record per channel (about 2 kB of the file per trial in all; the message
/// index entries themselves, 16 uncompressed bytes per message, are over half of the file
/// whatever the chunk size).
pub(super) const CHUNK_SIZE: usize = 128 << 10;

/// The chunks' zstd level: 1, zstd's fastest (the default, 3, spent more time compressing than
/// the whole trial took to simulate, for a file 10 % smaller).
const ZSTD_LEVEL: i32 = 1;
/// The chunks' `compression` field.
const ZSTD: &str = "zstd";

/// Record opcodes (spec, "Records").
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// The bytes of an opcode and a length: where a record's content starts.
const RECORD_PREFIX: usize = 1 + 8;
/// A Message record's fixed part: channel id, sequence, log and publish time.
const MESSAGE_HEADER: usize = 2 + 4 + 8 + 8;

fn format_error(msg: impl Into<String>) -> RecordError {
    RecordError::Format(format!("mcap: {}", msg.into()))
}

/// Little-endian encoding of MCAP's field types into a `Vec<u8>`.
trait Put {
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    /// A `String`: u32 byte length, then UTF-8.
    fn string(&mut self, s: &str);
    /// An opcode and a placeholder length; returns where the length goes, for [`Put::close`].
    fn open(&mut self, opcode: u8) -> usize;
    /// Writes the length of the record opened at `at`: every byte after its length field.
    fn close(&mut self, at: usize);
    /// A u32 byte length placeholder; returns where it goes, for [`Put::close_u32`].
    fn open_u32(&mut self) -> usize;
    /// Writes the byte length of everything after the placeholder at `at`.
    fn close_u32(&mut self, at: usize);
}

impl Put for Vec<u8> {
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        // Every string here is a name, topic or short text, far below 4 GiB.
        self.u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
    fn open(&mut self, opcode: u8) -> usize {
        self.push(opcode);
        let at = self.len();
        self.u64(0);
        at
    }
    fn close(&mut self, at: usize) {
        let len = (self.len() - at - 8) as u64;
        self[at..at + 8].copy_from_slice(&len.to_le_bytes());
    }
    fn open_u32(&mut self) -> usize {
        let at = self.len();
        self.u32(0);
        at
    }
    fn close_u32(&mut self, at: usize) {
        let len = (self.len() - at - 4) as u32;
        self[at..at + 4].copy_from_slice(&len.to_le_bytes());
    }
}

/// A `Map<string, string>` (sorted by key, as a `BTreeMap` iterates).
fn put_string_map<'a>(buf: &mut Vec<u8>, pairs: impl IntoIterator<Item = (&'a str, &'a str)>) {
    let at = buf.open_u32();
    for (k, v) in pairs {
        buf.string(k);
        buf.string(v);
    }
    buf.close_u32(at);
}

/// A schema as registered: its whole record, and whether the data section holds it yet.
#[derive(Debug)]
struct SchemaEntry {
    name: String,
    encoding: String,
    data: Vec<u8>,
    /// The Schema record (opcode to data), written once in a chunk and again in the summary.
    record: Vec<u8>,
    written: bool,
}

/// A channel: its record, message count, and this chunk's index of its messages.
#[derive(Debug)]
struct ChannelEntry {
    /// The Channel record, written in a chunk and again in the summary.
    record: Vec<u8>,
    message_count: u64,
    /// `(log_time, offset in the chunk's records)` of each of its messages in the open chunk.
    index: Vec<(u64, u64)>,
}

/// What the summary needs of a written chunk (spec, "Chunk Index").
#[derive(Debug)]
struct ChunkIndex {
    message_start_time: u64,
    message_end_time: u64,
    chunk_start_offset: u64,
    chunk_length: u64,
    /// Channel id → offset of its MessageIndex record, ascending by id.
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// Writes one MCAP file; see the [module documentation](self).
pub(super) struct McapWriter<W: Write> {
    out: W,
    /// The offset of the next byte written, from the start of the file.
    pos: u64,
    /// The CRC of the data section so far, from the start magic on.
    data_crc: crc32fast::Hasher,
    /// Set by a failed write to `out`; every later call then fails.
    failed: bool,
    finished: bool,
    /// The open chunk's records, uncompressed.
    chunk: Vec<u8>,
    /// The open chunk's first and last message log time.
    chunk_times: Option<(u64, u64)>,
    /// Channels (as ids) with messages in the open chunk, in the order of their first message.
    chunk_channels: Vec<u16>,
    chunk_size: usize,
    compressor: zstd::bulk::Compressor<'static>,
    /// A chunk's compressed bytes, reused.
    compressed: Vec<u8>,
    /// A record written outside chunks, reused.
    scratch: Vec<u8>,
    /// Schema id `i + 1` is `schemas[i]`.
    schemas: Vec<SchemaEntry>,
    /// Channel id `i + 1` is `channels[i]`.
    channels: Vec<ChannelEntry>,
    chunk_indexes: Vec<ChunkIndex>,
    /// Attachment Index records' contents (opcode to media type).
    attachment_indexes: Vec<Vec<u8>>,
    /// Metadata Index records' contents.
    metadata_indexes: Vec<Vec<u8>>,
    message_count: u64,
    /// The first and last message log time of the whole file.
    message_times: Option<(u64, u64)>,
}

impl<W: Write> McapWriter<W> {
    /// Starts a file on `out`, whose next byte is at `start` from the start of the file
    /// (0 for a new file): the magic and the Header record.
    pub(super) fn new(
        out: W,
        start: u64,
        profile: &str,
        library: &str,
    ) -> Result<Self, RecordError> {
        let compressor = zstd::bulk::Compressor::new(ZSTD_LEVEL)?;
        let mut w = McapWriter {
            out,
            pos: start,
            data_crc: crc32fast::Hasher::new(),
            failed: false,
            finished: false,
            chunk: Vec::with_capacity(CHUNK_SIZE + 4096),
            chunk_times: None,
            chunk_channels: Vec::new(),
            chunk_size: CHUNK_SIZE,
            compressor,
            compressed: Vec::new(),
            scratch: Vec::with_capacity(256),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            message_count: 0,
            message_times: None,
        };
        let mut rec = MAGIC.to_vec();
        let at = rec.open(op::HEADER);
        rec.string(profile);
        rec.string(library);
        rec.close(at);
        w.emit(&rec)?;
        Ok(w)
    }

    /// Sets the chunks' uncompressed size (tests make many chunks with a small one).
    #[cfg(test)]
    pub(super) fn set_chunk_size(&mut self, bytes: usize) {
        self.chunk_size = bytes;
    }

    /// Fails if the file is finished or an earlier write failed.
    fn check_open(&self) -> Result<(), RecordError> {
        if self.finished {
            Err(format_error("the recording is already finished"))
        } else if self.failed {
            Err(format_error("an earlier write to the file failed"))
        } else {
            Ok(())
        }
    }

    /// Writes `bytes` of the data section to `out`.
    fn emit(&mut self, bytes: &[u8]) -> Result<(), RecordError> {
        if let Err(e) = self.out.write_all(bytes) {
            self.failed = true;
            return Err(e.into());
        }
        self.data_crc.update(bytes);
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Registers a schema and returns its id; the same name, encoding and data give the same
    /// id. Its record is written with the first channel that uses it.
    pub(super) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> Result<u16, RecordError> {
        self.check_open()?;
        if let Some(i) = self
            .schemas
            .iter()
            .position(|s| s.name == name && s.encoding == encoding && s.data == data)
        {
            // At most u16::MAX entries (checked below), so i + 1 fits.
            return Ok(i as u16 + 1);
        }
        let id = u16::try_from(self.schemas.len() + 1)
            .map_err(|_| format_error("more than 65535 schemas"))?;
        let mut record = Vec::with_capacity(RECORD_PREFIX + 14 + name.len() + data.len());
        let at = record.open(op::SCHEMA);
        record.u16(id);
        record.string(name);
        record.string(encoding);
        record.u32(u32::try_from(data.len()).map_err(|_| format_error("a schema over 4 GiB"))?);
        record.extend_from_slice(data);
        record.close(at);
        self.schemas.push(SchemaEntry {
            name: name.to_string(),
            encoding: encoding.to_string(),
            data: data.to_vec(),
            record,
            written: false,
        });
        Ok(id)
    }

    /// Adds a channel on schema `schema_id` (from [`McapWriter::add_schema`]) with `metadata`
    /// (in key order, as MCAP maps are) and returns its id (1, 2, …); its record (and its
    /// schema's, the first time) goes into the open chunk.
    pub(super) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &[(&str, &str)],
    ) -> Result<u16, RecordError> {
        self.check_open()?;
        let schema = usize::from(schema_id)
            .checked_sub(1)
            .filter(|&i| i < self.schemas.len())
            .ok_or_else(|| format_error(format!("{topic}: unknown schema id {schema_id}")))?;
        let id = u16::try_from(self.channels.len() + 1)
            .map_err(|_| format_error("more than 65535 channels"))?;
        let mut record = Vec::with_capacity(RECORD_PREFIX + 16 + topic.len() + 64);
        let at = record.open(op::CHANNEL);
        record.u16(id);
        record.u16(schema_id);
        record.string(topic);
        record.string(message_encoding);
        put_string_map(&mut record, metadata.iter().copied());
        record.close(at);
        let s = &mut self.schemas[schema];
        if !s.written {
            self.chunk.extend_from_slice(&s.record);
            s.written = true;
        }
        self.chunk.extend_from_slice(&record);
        self.channels.push(ChannelEntry {
            record,
            message_count: 0,
            index: Vec::new(),
        });
        Ok(id)
    }

    /// Appends a message on `channel_id` (from [`McapWriter::add_channel`]) to the open chunk,
    /// with `log_time` as its publish time too; writes the chunk out once it is full.
    pub(super) fn message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.check_open()?;
        let chan = usize::from(channel_id)
            .checked_sub(1)
            .and_then(|i| self.channels.get_mut(i))
            .ok_or_else(|| format_error(format!("unknown channel id {channel_id}")))?;
        let offset = self.chunk.len() as u64;
        if chan.index.is_empty() {
            self.chunk_channels.push(channel_id);
        }
        chan.index.push((log_time, offset));
        chan.message_count += 1;
        self.message_count += 1;
        self.chunk_times = Some(match self.chunk_times {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });

        let c = &mut self.chunk;
        c.push(op::MESSAGE);
        c.u64((MESSAGE_HEADER + data.len()) as u64);
        c.u16(channel_id);
        c.u32(sequence);
        c.u64(log_time);
        c.u64(log_time);
        c.extend_from_slice(data);
        if self.chunk.len() >= self.chunk_size {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes the open chunk (if it holds anything) and its message indexes.
    fn close_chunk(&mut self) -> Result<(), RecordError> {
        if self.chunk.is_empty() {
            return Ok(());
        }
        let uncompressed_crc = crc32fast::hash(&self.chunk);
        self.compressed.clear();
        self.compressed
            .reserve(zstd::compress_bound(self.chunk.len()));
        if let Err(e) = self
            .compressor
            .compress_to_buffer(&self.chunk, &mut self.compressed)
        {
            // Nothing written, but the chunk's messages are counted: stop here.
            self.failed = true;
            return Err(e.into());
        }
        let (start_time, end_time) = self.chunk_times.unwrap_or((0, 0));
        let chunk_start_offset = self.pos;

        let mut rec = std::mem::take(&mut self.scratch);
        rec.clear();
        rec.push(op::CHUNK);
        let content = 8 + 8 + 8 + 4 + (4 + ZSTD.len()) + 8 + self.compressed.len();
        rec.u64(content as u64);
        rec.u64(start_time);
        rec.u64(end_time);
        rec.u64(self.chunk.len() as u64);
        rec.u32(uncompressed_crc);
        rec.string(ZSTD);
        rec.u64(self.compressed.len() as u64);
        let header = self.emit(&rec);
        let compressed = std::mem::take(&mut self.compressed);
        let body = header.and_then(|()| self.emit(&compressed));
        self.compressed = compressed;
        if let Err(e) = body {
            self.scratch = rec;
            return Err(e);
        }

        // One MessageIndex per channel, ascending by id.
        let mut ids = std::mem::take(&mut self.chunk_channels);
        ids.sort_unstable();
        let index_start = self.pos;
        let mut offsets = Vec::with_capacity(ids.len());
        rec.clear();
        for &id in &ids {
            let chan = &mut self.channels[usize::from(id) - 1];
            offsets.push((id, index_start + rec.len() as u64));
            let at = rec.open(op::MESSAGE_INDEX);
            rec.u16(id);
            rec.u32((chan.index.len() * 16) as u32);
            for &(t, off) in &chan.index {
                rec.u64(t);
                rec.u64(off);
            }
            rec.close(at);
            chan.index.clear();
        }
        let indexes = self.emit(&rec);
        self.scratch = rec;
        indexes?;
        ids.clear();
        self.chunk_channels = ids;

        self.chunk_indexes.push(ChunkIndex {
            message_start_time: start_time,
            message_end_time: end_time,
            chunk_start_offset,
            chunk_length: index_start - chunk_start_offset,
            message_index_offsets: offsets,
            message_index_length: self.pos - index_start,
            compressed_size: self.compressed.len() as u64,
            uncompressed_size: self.chunk.len() as u64,
        });
        if let Some((a, b)) = self.chunk_times.take() {
            self.message_times = Some(match self.message_times {
                None => (a, b),
                Some((s, e)) => (s.min(a), e.max(b)),
            });
        }
        self.chunk.clear();
        Ok(())
    }

    /// Writes one record outside chunks, closing the open chunk first: `build` puts it into the
    /// reused scratch buffer. Returns its offset and length, for its index record.
    fn outside_chunks(
        &mut self,
        build: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(u64, u64), RecordError> {
        self.check_open()?;
        self.close_chunk()?;
        let offset = self.pos;
        let mut rec = std::mem::take(&mut self.scratch);
        rec.clear();
        build(&mut rec);
        let written = self.emit(&rec);
        let length = rec.len() as u64;
        self.scratch = rec;
        written.map(|()| (offset, length))
    }

    /// Writes an Attachment record (outside chunks, closing the open one first), with the CRC
    /// of its fields.
    pub(super) fn attachment(
        &mut self,
        log_time: u64,
        create_time: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let (offset, length) = self.outside_chunks(|rec| {
            let at = rec.open(op::ATTACHMENT);
            rec.u64(log_time);
            rec.u64(create_time);
            rec.string(name);
            rec.string(media_type);
            rec.u64(data.len() as u64);
            rec.extend_from_slice(data);
            let crc = crc32fast::hash(&rec[at + 8..]);
            rec.u32(crc);
            rec.close(at);
        })?;

        let mut index = Vec::new();
        let at = index.open(op::ATTACHMENT_INDEX);
        index.u64(offset);
        index.u64(length);
        index.u64(log_time);
        index.u64(create_time);
        index.u64(data.len() as u64);
        index.string(name);
        index.string(media_type);
        index.close(at);
        self.attachment_indexes.push(index);
        Ok(())
    }

    /// Writes a Metadata record (outside chunks, closing the open one first).
    pub(super) fn metadata(
        &mut self,
        name: &str,
        pairs: &[(&str, &str)],
    ) -> Result<(), RecordError> {
        let (offset, length) = self.outside_chunks(|rec| {
            let at = rec.open(op::METADATA);
            rec.string(name);
            put_string_map(rec, pairs.iter().copied());
            rec.close(at);
        })?;

        let mut index = Vec::new();
        let at = index.open(op::METADATA_INDEX);
        index.u64(offset);
        index.u64(length);
        index.string(name);
        index.close(at);
        self.metadata_indexes.push(index);
        Ok(())
    }

    /// Writes the last chunk, DataEnd, the summary section, the footer and the magic, and
    /// flushes `out`. A second call does nothing; after a failed write it fails and writes
    /// nothing.
    pub(super) fn finish(&mut self) -> Result<(), RecordError> {
        if self.finished {
            return Ok(());
        }
        self.check_open()?;
        self.close_chunk()?;
        let mut rec = std::mem::take(&mut self.scratch);
        rec.clear();
        let data_crc = std::mem::take(&mut self.data_crc).finalize();
        let at = rec.open(op::DATA_END);
        rec.u32(data_crc);
        rec.close(at);
        let summary_start = self.pos + rec.len() as u64;
        let summary = self.summary(summary_start);
        rec.extend_from_slice(&summary);
        let written = self.out.write_all(&rec).and_then(|()| self.out.flush());
        self.finished = true;
        if let Err(e) = written {
            self.failed = true;
            return Err(e.into());
        }
        self.pos += rec.len() as u64;
        Ok(())
    }

    /// The summary section starting at file offset `start`, then the footer and the magic.
    fn summary(&self, start: u64) -> Vec<u8> {
        let mut s: Vec<u8> = Vec::new();
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |s: &Vec<u8>, opcode: u8, from: usize| {
            if s.len() > from {
                groups.push((opcode, start + from as u64, (s.len() - from) as u64));
            }
        };

        let from = s.len();
        for schema in self.schemas.iter().filter(|x| x.written) {
            s.extend_from_slice(&schema.record);
        }
        group(&s, op::SCHEMA, from);

        let from = s.len();
        for chan in &self.channels {
            s.extend_from_slice(&chan.record);
        }
        group(&s, op::CHANNEL, from);

        let from = s.len();
        let (start_time, end_time) = self.message_times.unwrap_or((0, 0));
        let at = s.open(op::STATISTICS);
        s.u64(self.message_count);
        // At most u16::MAX schemas and channels (add_schema and add_channel check).
        s.u16(self.schemas.iter().filter(|x| x.written).count() as u16);
        s.u32(self.channels.len() as u32);
        s.u32(self.attachment_indexes.len() as u32);
        s.u32(self.metadata_indexes.len() as u32);
        s.u32(self.chunk_indexes.len() as u32);
        s.u64(start_time);
        s.u64(end_time);
        let counts = s.open_u32();
        for (i, chan) in self.channels.iter().enumerate() {
            if chan.message_count > 0 {
                s.u16(i as u16 + 1);
                s.u64(chan.message_count);
            }
        }
        s.close_u32(counts);
        s.close(at);
        group(&s, op::STATISTICS, from);

        let from = s.len();
        for c in &self.chunk_indexes {
            let at = s.open(op::CHUNK_INDEX);
            s.u64(c.message_start_time);
            s.u64(c.message_end_time);
            s.u64(c.chunk_start_offset);
            s.u64(c.chunk_length);
            let map = s.open_u32();
            for &(id, offset) in &c.message_index_offsets {
                s.u16(id);
                s.u64(offset);
            }
            s.close_u32(map);
            s.u64(c.message_index_length);
            s.string(ZSTD);
            s.u64(c.compressed_size);
            s.u64(c.uncompressed_size);
            s.close(at);
        }
        group(&s, op::CHUNK_INDEX, from);

        let from = s.len();
        for index in &self.attachment_indexes {
            s.extend_from_slice(index);
        }
        group(&s, op::ATTACHMENT_INDEX, from);

        let from = s.len();
        for index in &self.metadata_indexes {
            s.extend_from_slice(index);
        }
        group(&s, op::METADATA_INDEX, from);

        let summary_offset_start = start + s.len() as u64;
        for (opcode, group_start, group_length) in groups {
            let at = s.open(op::SUMMARY_OFFSET);
            s.push(opcode);
            s.u64(group_start);
            s.u64(group_length);
            s.close(at);
        }

        // The summary CRC covers the summary section and the footer up to the CRC itself.
        s.push(op::FOOTER);
        s.u64(8 + 8 + 4);
        s.u64(start);
        s.u64(summary_offset_start);
        let crc = crc32fast::hash(&s);
        s.u32(crc);
        s.extend_from_slice(MAGIC);
        s
    }

    /// The underlying writer.
    pub(super) fn into_inner(self) -> W {
        self.out
    }
}
