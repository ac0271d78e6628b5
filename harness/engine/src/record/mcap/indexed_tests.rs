//! The container as an indexed reader sees it: files from [`McapSink`] read with the `mcap`
//! crate through their summary, chunk indexes and message indexes, every CRC checked, and the
//! statistics compared with what was recorded.

use super::tests::{new_sink_as, record};
use super::*;
use ::mcap::records::Record;
use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use ::mcap::{McapError, MessageStream, Summary};
use std::io::Cursor;

/// A message as (topic, sequence, log time, data).
type Msg = (String, u32, u64, Vec<u8>);

fn msg(m: ::mcap::Message<'_>) -> Msg {
    assert_eq!(m.publish_time, m.log_time);
    (
        m.channel.topic.clone(),
        m.sequence,
        m.log_time,
        m.data.to_vec(),
    )
}

/// Every message, read front to back (chunk by chunk, not through any index).
fn stream(bytes: &[u8]) -> Vec<Msg> {
    MessageStream::new(bytes)
        .expect("mcap opens")
        .map(|m| msg(m.expect("message reads")))
        .collect()
}

/// Reads every record front to back with every CRC checked (each chunk's before its records
/// are used, the data section's at DataEnd, the summary's at the footer); the records read.
fn checked_records(bytes: &[u8]) -> Result<usize, McapError> {
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true);
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = bytes;
    let mut records = 0;
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                ::mcap::parse_record(opcode, data)?;
                records += 1;
            }
        }
    }
    Ok(records)
}

fn le_u64(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"))
}

/// Checks that every chunk index points at a Chunk record that it describes, followed by the
/// MessageIndex records it names; returns the messages read through the chunk indexes (chunk
/// by chunk) and through the message indexes (each message sought by its index entry, in the
/// order of the entries' offsets).
fn indexed(bytes: &[u8]) -> (Summary, Vec<Msg>, Vec<Msg>) {
    let summary = Summary::read(bytes)
        .expect("summary reads")
        .expect("a summary section");
    let mut by_chunk = Vec::new();
    let mut by_index = Vec::new();
    let mut previous_end = 0;
    for index in &summary.chunk_indexes {
        let start = usize::try_from(index.chunk_start_offset).expect("offset");
        let end = start + usize::try_from(index.chunk_length).expect("length");
        assert!(start >= previous_end, "chunks in file order, apart");
        assert_eq!(bytes[start], 0x06, "a Chunk record at {start}");
        assert_eq!(le_u64(bytes, start + 1) + 9, index.chunk_length);
        match ::mcap::parse_record(0x06, &bytes[start + 9..end]) {
            Ok(Record::Chunk { header, data }) => {
                assert_eq!(header.message_start_time, index.message_start_time);
                assert_eq!(header.message_end_time, index.message_end_time);
                assert_eq!(header.compression, "zstd");
                assert_eq!(index.compression, "zstd");
                assert_eq!(header.compressed_size, index.compressed_size);
                assert_eq!(data.len() as u64, index.compressed_size);
                assert_eq!(header.uncompressed_size, index.uncompressed_size);
            }
            other => panic!("at the chunk index's offset: {other:?}"),
        }

        // The message indexes follow the chunk, one per channel, as the chunk index says.
        let indexes_end = end + usize::try_from(index.message_index_length).expect("length");
        let mut offsets: Vec<u64> = index.message_index_offsets.values().copied().collect();
        offsets.sort_unstable();
        assert_eq!(offsets.first().copied(), Some(end as u64));
        let found: Vec<(u64, u16)> = {
            let mut at = end as u64;
            ::mcap::read::LinearReader::sans_magic(&bytes[end..indexes_end])
                .map(|r| match r.expect("message index reads") {
                    Record::MessageIndex(i) => {
                        let here = at;
                        at += 9 + 2 + 4 + 16 * i.records.len() as u64;
                        (here, i.channel_id)
                    }
                    other => panic!("after the chunk: {other:?}"),
                })
                .collect()
        };
        let named: Vec<(u64, u16)> = index
            .message_index_offsets
            .iter()
            .map(|(id, off)| (*off, *id))
            .collect();
        assert_eq!(found, named, "message index offsets");

        let in_chunk: Vec<Msg> = summary
            .stream_chunk(bytes, index)
            .expect("chunk opens")
            .map(|m| msg(m.expect("message reads")))
            .collect();
        let times = in_chunk.iter().map(|m| m.2);
        assert_eq!(times.clone().min(), Some(index.message_start_time));
        assert_eq!(times.max(), Some(index.message_end_time));
        by_chunk.extend(in_chunk);

        let mut entries = Vec::new();
        for (channel, list) in summary
            .read_message_indexes(bytes, index)
            .expect("message indexes read")
        {
            entries.extend(list.into_iter().map(|e| (e, channel.clone())));
        }
        entries.sort_by_key(|(e, _)| e.offset);
        for (entry, channel) in entries {
            let m = summary
                .seek_message(bytes, index, &entry)
                .expect("the entry points at a message");
            assert_eq!(m.channel.id, channel.id);
            assert_eq!(m.log_time, entry.log_time);
            by_index.push(msg(m));
        }
        previous_end = indexes_end;
    }
    (summary, by_chunk, by_index)
}

fn synthetic(format: RecordFormat, chunk_size: Option<usize>) -> Vec<u8> {
    let mut file = Cursor::new(Vec::new());
    {
        let mut sink = new_sink_as(&mut file, format);
        if let (Some(bytes), Some(w)) = (chunk_size, sink.writer.as_mut()) {
            w.set_chunk_size(bytes);
        }
        record(&mut sink);
        sink.finish().expect("finish");
    }
    file.into_inner()
}

#[test]
fn indexed_reads_give_every_message() {
    for format in [RecordFormat::Protobuf, RecordFormat::Json] {
        let bytes = synthetic(format, None);
        let all = stream(&bytes);
        assert_eq!(all.len(), 23);
        let (summary, by_chunk, by_index) = indexed(&bytes);
        assert_eq!(summary.chunk_indexes.len(), 1);
        assert_eq!(by_chunk, all, "{format:?}: through the chunk indexes");
        assert_eq!(by_index, all, "{format:?}: through the message indexes");
        assert!(checked_records(&bytes).expect("every CRC holds") > 23);
    }
}

#[test]
fn statistics_count_exactly() {
    let bytes = synthetic(RecordFormat::Protobuf, None);
    let summary = Summary::read(&bytes)
        .expect("summary reads")
        .expect("a summary section");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, 23);
    // can, truth, events and result; channel ids in the order of first use.
    assert_eq!(stats.schema_count, 4);
    assert_eq!(summary.schemas.len(), 4);
    assert_eq!(stats.channel_count, 13);
    assert_eq!(stats.attachment_count, 1);
    assert_eq!(stats.metadata_count, 1);
    assert_eq!(stats.chunk_count, 1);
    // The run's result at 0; the trials' results, the last records, at 8 ms.
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(stats.message_end_time, 8_000_000);
    let counts: Vec<(u16, u64)> = stats
        .channel_message_counts
        .iter()
        .map(|(k, v)| (*k, *v))
        .collect();
    let per_trial = |first: u16, truth: u64| {
        [
            (first, 3),
            (first + 1, truth),
            (first + 2, 1),
            (first + 3, 1),
        ]
    };
    let mut want: Vec<(u16, u64)> = Vec::new();
    want.extend(per_trial(1, 2));
    want.extend(per_trial(5, 3));
    want.extend(per_trial(9, 2));
    want.push((13, 1));
    assert_eq!(counts, want);
    let topics: Vec<(u16, &str)> = [1, 2, 3, 4, 13]
        .iter()
        .map(|id| (*id, summary.channels[id].topic.as_str()))
        .collect();
    assert_eq!(
        topics,
        [
            (1, "/Kp=2_Ki=0.5/trial0/can"),
            (2, "/Kp=2_Ki=0.5/trial0/truth"),
            (3, "/Kp=2_Ki=0.5/trial0/events"),
            (4, "/Kp=2_Ki=0.5/trial0/result"),
            (13, RUN_RESULT_TOPIC),
        ]
    );
    // The counts agree with the messages themselves.
    let all = stream(&bytes);
    for (id, n) in &want {
        let topic = &summary.channels[id].topic;
        let got = all.iter().filter(|m| &m.0 == topic).count() as u64;
        assert_eq!(got, *n, "{topic}");
    }
}

#[test]
fn many_chunks_read_back_whole_and_in_order() {
    /// Records `trials` trials of `steps` steps (a frame and a values record each) with the
    /// given chunk size; the file and the messages as recorded, in call order.
    fn run(chunk_size: Option<usize>) -> (Vec<u8>, Vec<(String, u32, u64)>) {
        let mut file = Cursor::new(Vec::new());
        let mut calls = Vec::new();
        {
            let mut sink = new_sink_as(&mut file, RecordFormat::Protobuf);
            if let (Some(bytes), Some(w)) = (chunk_size, sink.writer.as_mut()) {
                w.set_chunk_size(bytes);
            }
            let f = CanFrame::standard(0x100, &[1, 2, 3]).expect("frame");
            for trial in 0..3u32 {
                sink.begin_trial("c", trial).expect("begin");
                for i in 0..400u32 {
                    let t = SimTime::from_micros(500 * u64::from(i));
                    sink.frame(t, "PLANT", &f).expect("frame");
                    sink.values(t, "truth", &["x"], &[f64::from(i)])
                        .expect("values");
                    calls.push((format!("/c/trial{trial}/can"), i, t.as_nanos()));
                    calls.push((format!("/c/trial{trial}/truth"), i, t.as_nanos()));
                }
            }
            sink.finish().expect("finish");
        }
        (file.into_inner(), calls)
    }
    let (small, calls) = run(Some(700));
    let (whole, _) = run(None);
    let got = stream(&small);
    let got_calls: Vec<(String, u32, u64)> = got.iter().map(|m| (m.0.clone(), m.1, m.2)).collect();
    assert_eq!(got_calls, calls, "every message, in the order written");
    assert_eq!(got, stream(&whole), "the same messages as in one chunk");

    let (summary, by_chunk, by_index) = indexed(&small);
    let chunks = summary.chunk_indexes.len();
    assert!(chunks > 50, "{chunks} chunks");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.chunk_count as usize, chunks);
    assert_eq!(stats.message_count, 2400);
    assert_eq!(by_chunk, got, "through the chunk indexes");
    assert_eq!(by_index, got, "through the message indexes");
    checked_records(&small).expect("every CRC holds");
    assert_eq!(summary.channels.len(), 6);
    assert!(small.len() > whole.len(), "small chunks compress worse");
}

/// Replaces the first `from` after `after` with `to` (same length).
fn patch(bytes: &[u8], after: usize, from: &[u8], to: &[u8]) -> Vec<u8> {
    let at = bytes[after..]
        .windows(from.len())
        .position(|w| w == from)
        .map(|i| i + after)
        .expect("the bytes to patch");
    let mut out = bytes.to_vec();
    out[at..at + to.len()].copy_from_slice(to);
    out
}

#[test]
fn the_crcs_catch_a_changed_byte() {
    let bytes = synthetic(RecordFormat::Protobuf, None);
    checked_records(&bytes).expect("the file as written");
    let summary = Summary::read(&bytes)
        .expect("summary reads")
        .expect("a summary section");
    let footer = ::mcap::read::footer(&bytes).expect("footer");

    // A key of the metadata record, outside chunks: only the data section CRC covers it.
    let data = patch(&bytes, 0, b"version", b"versioN");
    assert!(
        matches!(checked_records(&data), Err(McapError::BadDataCrc { .. })),
        "{:?}",
        checked_records(&data)
    );

    // A channel's topic in the summary section.
    let start = usize::try_from(footer.summary_start).expect("offset");
    let sum = patch(&bytes, start, b"/run/result", b"/run/resulT");
    assert!(
        matches!(checked_records(&sum), Err(McapError::BadSummaryCrc { .. })),
        "{:?}",
        checked_records(&sum)
    );

    // The chunk's CRC of its records.
    let chunk = usize::try_from(summary.chunk_indexes[0].chunk_start_offset).expect("offset");
    let mut crc = bytes.clone();
    crc[chunk + 9 + 24] ^= 1;
    assert!(
        matches!(checked_records(&crc), Err(McapError::BadChunkCrc { .. })),
        "{:?}",
        checked_records(&crc)
    );
}

/// A file that takes `room` bytes, then fails every write (a full disk).
struct FullDisk {
    bytes: Vec<u8>,
    room: usize,
}

impl std::io::Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = buf.len().min(self.room - self.bytes.len());
        if n == 0 && !buf.is_empty() {
            return Err(std::io::Error::other("disk full"));
        }
        self.bytes.extend_from_slice(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for FullDisk {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match pos {
            std::io::SeekFrom::Current(0) => Ok(self.bytes.len() as u64),
            _ => Err(std::io::Error::other("only the position")),
        }
    }
}

#[test]
fn a_failed_write_stops_the_file_there() {
    let whole = synthetic(RecordFormat::Protobuf, Some(700)).len();
    // Room for the header, attachment and metadata and part of the chunks.
    let room = whole / 2;
    let mut sink = McapSink::new(
        FullDisk {
            bytes: Vec::new(),
            room,
        },
        "step.toml",
        "name = \"step\"\nseed = 7\n",
        &[("seed", "7"), ("version", "0.1.0")],
    )
    .expect("the start fits");
    if let Some(w) = sink.writer.as_mut() {
        w.set_chunk_size(700);
    }
    let f = CanFrame::standard(0x100, &[1, 2, 3]).expect("frame");
    sink.begin_trial("a", 0).expect("begin");
    let mut first_error = None;
    for i in 0..2000u64 {
        if let Err(e) = sink.frame(SimTime::from_micros(i), "PLANT", &f) {
            first_error = Some((i, e));
            break;
        }
    }
    let (at, e) = first_error.expect("the disk fills");
    assert!(matches!(e, RecordError::Io(_)), "{e:?}");
    assert!(at > 10, "messages went in before ({at})");
    // Every later call fails, and nothing more is written.
    let refused = sink.frame(SimTime::from_micros(at + 1), "PLANT", &f);
    assert!(
        matches!(refused, Err(RecordError::Format(_))),
        "{refused:?}"
    );
    let finished = sink.finish();
    assert!(finished.is_err(), "finish reports the failure");
    assert!(sink.finish().is_ok(), "a second finish does nothing");
    let disk = sink.into_inner().expect("the writer is kept");
    assert_eq!(disk.bytes.len(), room, "truncated where the disk filled");
    assert!(!disk.bytes.ends_with(::mcap::MAGIC));
}
