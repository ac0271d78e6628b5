//! A bounded reader of MCAP records: every length and every chunk checked before anything is
//! sized or decompressed from it (issue 14).

use ::mcap::records::Record;

/// The most a recording's chunks may decompress to, in all: 4 GiB, 16 times the largest input
/// file read ([`hilbench_core::files::MAX_INPUT_BYTES`]); hilbench's own chunks compress
/// about 5:1.
pub const MAX_DECOMPRESSED_BYTES: u64 = 16 * hilbench_core::files::MAX_INPUT_BYTES;

/// Every chunk's header checked before anything is decompressed: the `mcap` crate sizes its
/// buffer from the header's `uncompressed_size`, so one flipped byte there asked for 3.4e18
/// bytes and aborted the process (issue 14). A chunk must name a compression this build reads
/// ("" or "zstd"), an uncompressed chunk must be as long as it says, and the chunks together
/// may decompress to at most [`MAX_DECOMPRESSED_BYTES`].
pub(crate) fn check_chunks(bytes: &[u8]) -> Result<(), String> {
    let mut total = 0u64;
    for (i, record) in BoundedRecords::chunks(bytes).enumerate() {
        let record = record.map_err(|e| format!("corrupt or truncated MCAP: {e}"))?;
        let ::mcap::records::Record::Chunk { header, data } = record else {
            continue;
        };
        let size = header.uncompressed_size;
        match header.compression.as_str() {
            "zstd" => {}
            "" if size == data.len() as u64 => {}
            "" => {
                return Err(format!(
                    "record {i}: an uncompressed chunk of {} bytes claims {size}",
                    data.len()
                ))
            }
            other => {
                return Err(format!(
                    "record {i}: chunk compression `{other}` (this build reads zstd and none)"
                ))
            }
        }
        total = total.saturating_add(size);
        if total > MAX_DECOMPRESSED_BYTES {
            return Err(format!(
                "record {i}: the chunks decompress to more than {MAX_DECOMPRESSED_BYTES} bytes \
                 (this one claims {size}): corrupt, or not a hilbench recording"
            ));
        }
    }
    Ok(())
}

/// The longest record a recording may hold, in or out of a chunk: hilbench's are a few hundred
/// bytes (the attached scenario a few kB).
pub const MAX_RECORD_BYTES: usize = 64 << 20;

/// A recording's records, chunks unpacked, as the `mcap` crate's `ChunkFlattener` reads them
/// but bounded: every record's length is checked against [`MAX_RECORD_BYTES`] before a buffer
/// is sized for it (a corrupted length inside a chunk made `ChunkFlattener` ask for 6.9e18
/// bytes), and each chunk's CRC is checked. After an error it yields nothing more (the crate's
/// reader may repeat its error forever).
pub(crate) struct BoundedRecords<'a> {
    buf: &'a [u8],
    reader: ::mcap::sans_io::LinearReader,
    failed: bool,
}

impl<'a> BoundedRecords<'a> {
    /// The records of recording `bytes` (the file `path`), once it is known to be MCAP and its
    /// chunks pass [`check_chunks`]: what every reader of a recording opens it with.
    pub(crate) fn open(
        bytes: &'a [u8],
        path: &std::path::Path,
    ) -> Result<Self, super::ReplayError> {
        if !bytes.starts_with(::mcap::MAGIC) {
            return Err(super::ReplayError::NotMcap {
                path: path.to_path_buf(),
            });
        }
        check_chunks(bytes).map_err(|detail| super::ReplayError::Malformed {
            path: path.to_path_buf(),
            detail,
        })?;
        Ok(Self::new(bytes))
    }

    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self::with_options(
            buf,
            ::mcap::sans_io::LinearReaderOptions::default().with_validate_chunk_crcs(true),
        )
    }

    /// The records with each chunk as it is, not decompressed.
    pub(crate) fn chunks(buf: &'a [u8]) -> Self {
        Self::with_options(
            buf,
            ::mcap::sans_io::LinearReaderOptions::default().with_emit_chunks(true),
        )
    }

    fn with_options(buf: &'a [u8], options: ::mcap::sans_io::LinearReaderOptions) -> Self {
        BoundedRecords {
            buf,
            reader: ::mcap::sans_io::LinearReader::new_with_options(
                options.with_record_length_limit(MAX_RECORD_BYTES),
            ),
            failed: false,
        }
    }
}

/// An attachment record's body too short for its own header and CRC, which `mcap::parse_record`
/// slices without checking (a panic: `body.len() - 4` past the header).
fn check_attachment(opcode: u8, body: &[u8]) -> Result<(), ::mcap::McapError> {
    if opcode != ::mcap::records::op::ATTACHMENT {
        return Ok(());
    }
    let short = || ::mcap::McapError::BadAttachmentLength {
        header: 0,
        available: body.len() as u64,
    };
    let u32_at = |at: usize| -> Option<usize> {
        let b = body.get(at..at.checked_add(4)?)?;
        usize::try_from(u32::from_le_bytes(b.try_into().ok()?)).ok()
    };
    // log_time, create_time (u64 each), name and media_type (u32 length + bytes), data_len
    // (u64), the data, the CRC (u32).
    let name_end = u32_at(16)
        .and_then(|n| n.checked_add(20))
        .ok_or_else(short)?;
    let media_end = u32_at(name_end)
        .and_then(|n| n.checked_add(name_end + 4))
        .ok_or_else(short)?;
    let header_len = media_end.checked_add(8).ok_or_else(short)?;
    if body.len() < header_len.saturating_add(4) {
        return Err(short());
    }
    Ok(())
}

impl Iterator for BoundedRecords<'_> {
    type Item = Result<Record<'static>, ::mcap::McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        while let Some(event) = self.reader.next_event() {
            let out = match event {
                Ok(::mcap::sans_io::LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.buf.len());
                    self.reader.insert(len).copy_from_slice(&self.buf[..len]);
                    self.reader.notify_read(len);
                    self.buf = &self.buf[len..];
                    continue;
                }
                Ok(::mcap::sans_io::LinearReadEvent::Record { data, opcode }) => {
                    check_attachment(opcode, data)
                        .and_then(|()| ::mcap::parse_record(opcode, data).map(Record::into_owned))
                }
                Err(e) => Err(e),
            };
            self.failed = out.is_err();
            return Some(out);
        }
        None
    }
}
