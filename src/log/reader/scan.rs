//! The walk over a log's bytes: record framing checked by hand, chunks
//! opened (CRC, decompression) one at a time, damage told from truncation,
//! resynchronisation after a bad record, and the summary section's channels
//! and chunk index.

use super::super::types::SkippedChunk;
use super::super::METADATA_NAME;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;

pub(super) const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// Largest record or (decompressed) chunk the reader accepts.
pub(super) const MAX_RECORD_BYTES: usize = 64 << 20;

pub(super) const OP_FOOTER: u8 = 0x02;
pub(super) const OP_SCHEMA: u8 = 0x03;
pub(super) const OP_CHANNEL: u8 = 0x04;
pub(super) const OP_MESSAGE: u8 = 0x05;
pub(super) const OP_CHUNK: u8 = 0x06;
pub(super) const OP_CHUNK_INDEX: u8 = 0x08;
pub(super) const OP_METADATA: u8 = 0x0C;
pub(super) const OP_DATA_END: u8 = 0x0F;
/// Opcodes above this are not in the MCAP spec; our writer uses none.
pub(super) const OP_MAX: u8 = 0x0F;
/// Opcode and length prefix of every record.
pub(super) const FRAME_BYTES: usize = 9;
/// A footer record: frame plus summary start, summary offset start and CRC.
pub(super) const FOOTER_BYTES: usize = FRAME_BYTES + 20;
/// Most bytes a footer may be followed by: the 8-byte end magic, and damage
/// to it (inserted bytes).
const FOOTER_TAIL_SLACK: usize = 64;

pub(super) struct ChannelDef {
    pub(super) id: u16,
    pub(super) topic: String,
    pub(super) encoding: String,
}

/// A record inside a chunk (or, in an unchunked file, at the top level).
pub(super) enum Inner {
    Channel(ChannelDef),
    Message { channel_id: u16, sequence: u32, data: Vec<u8> },
}

/// What the walk found at one offset of the file.
pub(super) enum Unit {
    Chunk(Vec<Inner>),
    Loose(Inner),
    /// A chunk that was skipped.
    Lost,
}

/// One record's frame.
pub(super) enum Frame {
    Record {
        op: u8,
        body: Range<usize>,
    },
    /// The file ends inside the frame or the body.
    Incomplete,
    Malformed(String),
}

pub(super) fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    let bytes: [u8; 8] = b.get(at..at.checked_add(8)?)?.try_into().ok()?;
    Some(u64::from_le_bytes(bytes))
}

pub(super) fn frame_at(b: &[u8], pos: usize) -> Frame {
    let Some(&op) = b.get(pos) else { return Frame::Incomplete };
    if op == 0 || op > OP_MAX {
        return Frame::Malformed(format!("unknown record opcode 0x{op:02x}"));
    }
    let Some(len) = u64_at(b, pos + 1) else { return Frame::Incomplete };
    let start = pos + FRAME_BYTES;
    if len > (b.len() - start) as u64 {
        return Frame::Incomplete;
    }
    Frame::Record { op, body: start..start + len as usize }
}

pub(super) fn op_name(op: u8) -> &'static str {
    match op {
        0x01 => "header",
        OP_FOOTER => "footer",
        OP_SCHEMA => "schema",
        OP_CHANNEL => "channel",
        OP_MESSAGE => "message",
        OP_CHUNK => "chunk",
        0x07 => "message index",
        OP_CHUNK_INDEX => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        OP_METADATA => "metadata",
        0x0D => "metadata index",
        0x0E => "summary offset",
        OP_DATA_END => "data end",
        _ => "unknown",
    }
}

pub(super) fn describe(e: &McapError) -> String {
    match e {
        McapError::BadChunkCrc { saved, calculated } => {
            format!("CRC mismatch (stored 0x{saved:08x}, computed 0x{calculated:08x})")
        }
        McapError::DecompressionError(d) => format!("bad compression ({d})"),
        McapError::UnsupportedCompression(c) => format!("unknown compression {c:?}"),
        e => format!("malformed records ({e})"),
    }
}

/// Checks and opens one chunk record (`record` starts at its opcode). The
/// crate's linear reader does the CRC, the decompression and the inner
/// framing; a fake footer after the chunk tells a complete read from one that
/// stopped early. Nothing of a chunk that fails is returned.
pub(super) fn decode_chunk(record: &[u8]) -> Result<Vec<Inner>, String> {
    let mut input = Vec::with_capacity(record.len() + FOOTER_BYTES + MCAP_MAGIC.len());
    input.extend_from_slice(record);
    input.push(OP_FOOTER);
    input.extend_from_slice(&20u64.to_le_bytes());
    input.extend_from_slice(&[0; 20]);
    input.extend_from_slice(MCAP_MAGIC);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(MAX_RECORD_BYTES),
    );
    let mut rest = &input[..];
    let mut items = Vec::new();
    let mut finished = false;
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| describe(&e))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                match mcap::parse_record(opcode, data).map_err(|e| describe(&e))? {
                    Record::Channel(c) => items.push(Inner::Channel(ChannelDef {
                        id: c.id,
                        topic: c.topic,
                        encoding: c.message_encoding,
                    })),
                    Record::Message { header, data } => items.push(Inner::Message {
                        channel_id: header.channel_id,
                        sequence: header.sequence,
                        data: data.into_owned(),
                    }),
                    Record::Footer(_) => finished = true,
                    _ => {}
                }
            }
        }
    }
    if !finished {
        return Err("malformed records (the chunk's records end early)".into());
    }
    Ok(items)
}

/// The footer at the very end of the file, when the file ends with one.
pub(super) fn footer_at_end(b: &[u8]) -> Option<usize> {
    let pos = b.len().checked_sub(FOOTER_BYTES + MCAP_MAGIC.len())?;
    (pos >= MCAP_MAGIC.len() && b.ends_with(MCAP_MAGIC) && b[pos] == OP_FOOTER && u64_at(b, pos + 1) == Some(20))
        .then_some(pos)
}

/// The walk over the file's records.
pub(super) struct Walk<'a> {
    pub(super) bytes: &'a [u8],
    /// Everything found, by offset.
    pub(super) units: BTreeMap<usize, Unit>,
    pub(super) skipped: Vec<SkippedChunk>,
    pub(super) other: Vec<String>,
    pub(super) metadata: Vec<(String, BTreeMap<String, String>)>,
    pub(super) data_end: Option<usize>,
    pub(super) footer: Option<usize>,
    pub(super) truncated: bool,
    /// A data-section CRC mismatch; reported only when nothing else in the
    /// data section explains it.
    pub(super) data_crc_note: Option<String>,
    /// End of the last record that checked itself (a chunk that passed its
    /// CRC, the metadata, the data end). The records after it (message
    /// indexes, ...) carry no check, so after a failure the search for the
    /// next good record starts here: a damaged length in one of them may
    /// have swallowed the start of the next chunk.
    pub(super) last_good_end: usize,
    /// Byte ranges of the chunks read (start -> end).
    pub(super) chunk_ends: BTreeMap<usize, usize>,
}

impl<'a> Walk<'a> {
    pub(super) fn new(bytes: &'a [u8]) -> Self {
        Walk {
            bytes,
            units: BTreeMap::new(),
            skipped: Vec::new(),
            other: Vec::new(),
            metadata: Vec::new(),
            data_end: None,
            footer: footer_at_end(bytes),
            truncated: false,
            data_crc_note: None,
            last_good_end: MCAP_MAGIC.len(),
            chunk_ends: BTreeMap::new(),
        }
    }

    fn chunk_read(&mut self, start: usize, end: usize, items: Vec<Inner>) {
        self.units.insert(start, Unit::Chunk(items));
        self.chunk_ends.insert(start, end);
    }

    /// A data-end record checks itself only by what follows it: a 4-byte
    /// body and a well-framed record after it, or, met in order (`cut_ok`),
    /// the end of a file cut there.
    fn data_end_at(&self, body: &Range<usize>, cut_ok: bool) -> bool {
        body.len() == 4
            && match frame_at(self.bytes, body.end) {
                Frame::Record { .. } => true,
                Frame::Incomplete => cut_ok,
                Frame::Malformed(_) => false,
            }
    }

    /// A footer is 20 bytes and ends the file, but for its magic (cut or
    /// damaged): one in the middle of the file is damage that parses as a
    /// footer, and must not end the walk.
    fn footer_at(&self, body: &Range<usize>) -> bool {
        body.len() == FOOTER_BYTES - FRAME_BYTES && self.bytes.len() - body.end <= FOOTER_TAIL_SLACK
    }

    /// Whether the bytes after a footer ending at `footer_end` are the
    /// start of the end magic (a writer killed while writing it).
    fn cut_in_magic(&self, footer_end: usize) -> bool {
        let tail = &self.bytes[footer_end..];
        tail.len() < MCAP_MAGIC.len() && MCAP_MAGIC.starts_with(tail)
    }

    /// Damage can frame its way past an intact chunk: a record between
    /// chunks carries no CRC, and a damaged one may parse with a length
    /// that runs over the next chunk. After any damage or a cut, the bytes
    /// outside the chunks read are therefore searched for every chunk
    /// record that passes its CRC, so each chunk whose own bytes are
    /// intact is read whatever happened around it.
    pub(super) fn rescan(&mut self) {
        let b = self.bytes;
        let mut q = MCAP_MAGIC.len();
        while q + FRAME_BYTES <= b.len() {
            if let Some((_, &end)) = self.chunk_ends.range(..=q).next_back().filter(|(_, &end)| end > q) {
                q = end;
                continue;
            }
            if b[q] == OP_CHUNK && !matches!(self.units.get(&q), Some(Unit::Chunk(_))) {
                if let Frame::Record { body, .. } = frame_at(b, q) {
                    if body.len() <= MAX_RECORD_BYTES {
                        if let Ok(items) = decode_chunk(&b[q..body.end]) {
                            self.chunk_read(q, body.end, items);
                            self.skipped.retain(|s| s.offset as usize != q);
                            q = body.end;
                            continue;
                        }
                    }
                }
            }
            q += 1;
        }
    }

    fn metadata_at(&self, body: Range<usize>) -> Option<mcap::records::Metadata> {
        match mcap::parse_record(OP_METADATA, &self.bytes[body]) {
            Ok(Record::Metadata(m)) => Some(m),
            _ => None,
        }
    }

    /// The next offset after `from` where a record that checks itself
    /// starts: a chunk passing its CRC, our metadata record, a data-end
    /// record followed by a well-framed record, or the footer.
    fn resync(&self, from: usize) -> Option<usize> {
        let b = self.bytes;
        for q in from..b.len() {
            if Some(q) == self.footer {
                return Some(q);
            }
            let op = b[q];
            if !matches!(op, OP_CHUNK | OP_METADATA | OP_DATA_END) {
                continue;
            }
            let Frame::Record { body, .. } = frame_at(b, q) else { continue };
            let ok = match op {
                OP_CHUNK => body.len() <= MAX_RECORD_BYTES && decode_chunk(&b[q..body.end]).is_ok(),
                OP_METADATA => self.metadata_at(body).is_some_and(|m| m.name == METADATA_NAME),
                _ => self.data_end_at(&body, false),
            };
            if ok {
                return Some(q);
            }
        }
        None
    }

    pub(super) fn run(&mut self) {
        let b = self.bytes;
        let mut pos = MCAP_MAGIC.len();
        loop {
            if pos >= b.len() {
                // Every record was whole, but no footer: cut at a record boundary.
                self.truncated = true;
                return;
            }
            let (op, body) = match frame_at(b, pos) {
                Frame::Record { op, body } => (op, body),
                Frame::Incomplete => {
                    // A truncated file ends here; a damaged length field
                    // leaves readable records after it.
                    let Some(q) = self.resync(self.last_good_end.max(MCAP_MAGIC.len())) else {
                        self.truncated = true;
                        return;
                    };
                    let what = "its length runs past the end of the file (damaged length field)";
                    if b[pos] == OP_CHUNK {
                        self.lost_chunk(pos, what.to_string());
                    } else {
                        self.other.push(format!("{} record at offset {pos}: {what}", op_name(b[pos])));
                    }
                    pos = q;
                    continue;
                }
                Frame::Malformed(reason) => match self.resync(self.last_good_end.max(MCAP_MAGIC.len())) {
                    Some(q) => {
                        self.other.push(format!("offset {pos}: not an MCAP record ({reason}); resumed at offset {q}"));
                        pos = q;
                        continue;
                    }
                    None => {
                        self.other.push(format!("offset {pos}: {reason}; nothing readable after it"));
                        self.truncated = true;
                        return;
                    }
                },
            };
            let end = body.end;
            let in_data = self.data_end.is_none();
            let record = mcap::parse_record(op, &b[body.clone()]);
            let parsed = match (op, record) {
                (OP_CHUNK, _) => {
                    match decode_chunk(&b[pos..end]) {
                        Ok(items) => {
                            self.chunk_read(pos, end, items);
                            self.last_good_end = end;
                        }
                        Err(reason) => {
                            self.lost_chunk(pos, reason);
                            // Its length may be the damaged part: find the next chunk.
                            match self.resync(self.last_good_end.max(MCAP_MAGIC.len())) {
                                Some(q) => pos = q,
                                None => {
                                    self.truncated = self.footer.is_none();
                                    return;
                                }
                            }
                            continue;
                        }
                    }
                    true
                }
                (_, Err(_)) => false,
                (_, Ok(Record::Metadata(m))) => {
                    self.metadata.push((m.name, m.metadata));
                    self.last_good_end = end;
                    true
                }
                // Damage ahead can frame bytes as a data end: trusted only
                // as resync trusts one.
                (_, Ok(Record::DataEnd(_))) if !self.data_end_at(&body, true) => false,
                (_, Ok(Record::DataEnd(d))) => {
                    if d.data_section_crc != 0 {
                        let now = crc32fast::hash(&b[..pos]);
                        if now != d.data_section_crc {
                            self.data_crc_note = Some(format!(
                                "data section CRC mismatch (stored 0x{:08x}, computed 0x{now:08x}): \
                                 damage outside the chunks (header, metadata or message indexes)",
                                d.data_section_crc
                            ));
                        }
                    }
                    self.data_end = Some(pos);
                    self.last_good_end = end;
                    true
                }
                // A footer ends the file; one that does not is damage that
                // looks like a footer, and the walk goes on past it.
                (_, Ok(Record::Footer(_))) if !self.footer_at(&body) => false,
                (_, Ok(Record::Footer(_))) => {
                    let tail = &b[end..];
                    if tail == MCAP_MAGIC {
                    } else if self.cut_in_magic(end) {
                        // Cut while writing the closing magic.
                        self.truncated = true;
                    } else {
                        self.other.push(format!(
                            "the {} bytes after the footer at offset {pos} are not the MCAP end magic",
                            tail.len()
                        ));
                    }
                    return;
                }
                (_, Ok(Record::Channel(c))) => {
                    // The summary repeats the channels; only the data
                    // section's count here (the summary's are CRC-checked below).
                    if in_data {
                        let def = ChannelDef { id: c.id, topic: c.topic, encoding: c.message_encoding };
                        self.units.insert(pos, Unit::Loose(Inner::Channel(def)));
                    }
                    true
                }
                (_, Ok(Record::Message { header, data })) => {
                    if in_data {
                        let m = Inner::Message {
                            channel_id: header.channel_id,
                            sequence: header.sequence,
                            data: data.into_owned(),
                        };
                        self.units.insert(pos, Unit::Loose(m));
                    }
                    true
                }
                (_, Ok(_)) => true,
            };
            if parsed {
                pos = end;
            } else {
                let reason = format!("malformed {} record at offset {pos}", op_name(op));
                match self.resync(self.last_good_end.max(MCAP_MAGIC.len())) {
                    Some(q) => {
                        self.other.push(format!("{reason}; skipped to offset {q}"));
                        pos = q;
                    }
                    None => {
                        self.other.push(format!("{reason}; nothing readable after it"));
                        self.truncated = self.footer.is_none();
                        return;
                    }
                }
            }
        }
    }

    fn lost_chunk(&mut self, offset: usize, reason: String) {
        self.skipped.push(SkippedChunk { offset: offset as u64, reason });
        self.units.insert(offset, Unit::Lost);
    }

    /// The summary section's channels, checked by the summary CRC, and its
    /// chunk index applied: an indexed chunk the walk did not meet is read
    /// at its offset, or reported.
    pub(super) fn summary(&mut self) -> Vec<ChannelDef> {
        let b = self.bytes;
        let Some(fpos) = self.footer else { return Vec::new() };
        let Ok(Record::Footer(f)) = mcap::parse_record(OP_FOOTER, &b[fpos + FRAME_BYTES..fpos + FOOTER_BYTES]) else {
            return Vec::new();
        };
        if f.summary_start == 0 {
            return Vec::new();
        }
        let crc_end = fpos + FRAME_BYTES + 16;
        let mut starts: Vec<usize> = Vec::new();
        if let Ok(s) = usize::try_from(f.summary_start) {
            starts.push(s);
        }
        // Inserted or deleted bytes move the summary: it follows the data end.
        if let Some(d) = self.data_end {
            starts.push(d + FRAME_BYTES + 4);
        }
        let valid = starts.iter().copied().find(|&s| {
            s >= MCAP_MAGIC.len()
                && s <= fpos
                && (f.summary_crc == 0 || crc32fast::hash(&b[s..crc_end]) == f.summary_crc)
        });
        let Some(start) = valid else {
            self.other
                .push(format!("summary section CRC mismatch (footer at offset {fpos}): the summary was not used"));
            return Vec::new();
        };
        let shift = start as i64 - f.summary_start as i64;
        let mut channels = Vec::new();
        let mut index = Vec::new();
        let mut pos = start;
        while pos < fpos {
            let Frame::Record { op, body } = frame_at(b, pos) else { break };
            match mcap::parse_record(op, &b[body.clone()]) {
                Ok(Record::Channel(c)) => {
                    channels.push(ChannelDef { id: c.id, topic: c.topic, encoding: c.message_encoding })
                }
                Ok(Record::ChunkIndex(ci)) => index.push(ci.chunk_start_offset),
                _ => {}
            }
            pos = body.end;
        }
        let known: BTreeSet<usize> = self.units.keys().copied().collect();
        for offset in index {
            // The index holds the offsets as written; after inserted or
            // deleted bytes, the chunks past that point moved with the summary.
            let candidates = [offset as i64, offset as i64 + shift];
            let candidates: Vec<usize> = candidates.iter().filter_map(|&o| usize::try_from(o).ok()).collect();
            if candidates.iter().any(|o| known.contains(o)) {
                continue;
            }
            let found = candidates.iter().find_map(|&o| match frame_at(b, o) {
                Frame::Record { op: OP_CHUNK, body } => decode_chunk(&b[o..body.end]).ok().map(|items| (o, items)),
                _ => None,
            });
            match found {
                Some((o, items)) => {
                    let end = match frame_at(b, o) {
                        Frame::Record { body, .. } => body.end,
                        _ => o,
                    };
                    self.chunk_read(o, end, items);
                }
                None => self.lost_chunk(
                    candidates.last().copied().unwrap_or(0),
                    "listed in the summary's chunk index but not readable there".into(),
                ),
            }
        }
        self.skipped.sort_by_key(|s| s.offset);
        channels
    }
}
