//! The MCAP container, written record by record (<https://mcap.dev/spec>): small messages are
//! gathered into chunks with their message indexes; a message as long as the print is
//! streamed from its spool files into a chunk of its own; the summary (schemas, channels,
//! statistics, chunk indexes) and the footer close the file. Chunks are not compressed.

use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom, Write};

/// The file's first and last eight bytes.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

const HEADER: u8 = 0x01;
const FOOTER: u8 = 0x02;
const SCHEMA: u8 = 0x03;
const CHANNEL: u8 = 0x04;
const MESSAGE: u8 = 0x05;
const CHUNK: u8 = 0x06;
const MESSAGE_INDEX: u8 = 0x07;
const CHUNK_INDEX: u8 = 0x08;
const STATISTICS: u8 = 0x0B;
const SUMMARY_OFFSET: u8 = 0x0E;
const DATA_END: u8 = 0x0F;

/// A chunk is closed once its records reach this size: small enough to bound memory, large
/// enough that the indexes stay a small part of the file.
const CHUNK_BYTES: usize = 1 << 20;

/// A schema: a message type and its `ros2msg` definition.
pub struct Schema {
    pub id: u16,
    pub name: &'static str,
    pub text: String,
}

/// A channel: a topic, its schema and metadata.
pub struct Channel {
    pub id: u16,
    pub schema: u16,
    pub topic: &'static str,
    pub metadata: Vec<(&'static str, String)>,
}

/// A piece of a streamed message: bytes in memory, or a whole spool file.
pub enum Part<'a> {
    Bytes(&'a [u8]),
    File(&'a mut std::fs::File),
}

impl Part<'_> {
    fn len(&mut self) -> std::io::Result<u64> {
        match self {
            Part::Bytes(b) => Ok(b.len() as u64),
            Part::File(f) => f.seek(SeekFrom::End(0)),
        }
    }

    /// Feeds every byte, in order, to `f`.
    fn each(&mut self, f: &mut dyn FnMut(&[u8]) -> std::io::Result<()>) -> std::io::Result<()> {
        match self {
            Part::Bytes(b) => f(b),
            Part::File(file) => {
                file.seek(SeekFrom::Start(0))?;
                let mut buf = vec![0; 1 << 16];
                loop {
                    let n = file.read(&mut buf)?;
                    if n == 0 {
                        return Ok(());
                    }
                    f(&buf[..n])?;
                }
            }
        }
    }
}

/// Little-endian field encoders for record bodies.
#[derive(Default)]
struct Body(Vec<u8>);

impl Body {
    fn u8(&mut self, x: u8) -> &mut Self {
        self.0.push(x);
        self
    }
    fn u16(&mut self, x: u16) -> &mut Self {
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    fn u32(&mut self, x: u32) -> &mut Self {
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    fn u64(&mut self, x: u64) -> &mut Self {
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.0.extend_from_slice(b);
        self
    }
    fn string(&mut self, s: &str) -> &mut Self {
        self.bytes(s.as_bytes())
    }
    /// A map or array: its byte length, then what `f` writes.
    fn group(&mut self, f: impl FnOnce(&mut Body)) -> &mut Self {
        let mut inner = Body::default();
        f(&mut inner);
        self.bytes(&inner.0)
    }
    /// The record with this body, opcode and length first.
    fn record(&self, op: u8) -> Vec<u8> {
        let mut r = Vec::with_capacity(9 + self.0.len());
        r.push(op);
        r.extend_from_slice(&(self.0.len() as u64).to_le_bytes());
        r.extend_from_slice(&self.0);
        r
    }
}

struct ChunkIndex {
    start: u64,
    end: u64,
    offset: u64,
    length: u64,
    index_offsets: Vec<(u16, u64)>,
    index_length: u64,
    size: u64,
}

/// The chunk being filled.
#[derive(Default)]
struct OpenChunk {
    records: Vec<u8>,
    times: Option<(u64, u64)>,
    /// Per channel: (log time, offset of the message record in `records`).
    index: BTreeMap<u16, Vec<(u64, u64)>>,
}

/// Writes an MCAP file to `out`, counting its position and the data section's CRC.
pub struct McapWriter<W: Write> {
    out: W,
    position: u64,
    crc: crc32fast::Hasher,
    chunk: OpenChunk,
    chunks: Vec<ChunkIndex>,
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    counts: BTreeMap<u16, u64>,
    times: Option<(u64, u64)>,
}

impl<W: Write> McapWriter<W> {
    /// Starts the file: magic, header (profile and library), schemas and channels.
    pub fn new(
        out: W,
        profile: &str,
        library: &str,
        schemas: &[Schema],
        channels: &[Channel],
    ) -> std::io::Result<Self> {
        let mut w = McapWriter {
            out,
            position: 0,
            crc: crc32fast::Hasher::new(),
            chunk: OpenChunk::default(),
            chunks: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            counts: BTreeMap::new(),
            times: None,
        };
        w.put(MAGIC)?;
        w.put(
            &Body::default()
                .string(profile)
                .string(library)
                .record(HEADER),
        )?;
        for s in schemas {
            let r = Body::default()
                .u16(s.id)
                .string(s.name)
                .string("ros2msg")
                .bytes(s.text.as_bytes())
                .record(SCHEMA);
            w.put(&r)?;
            w.schemas.push(r);
        }
        for c in channels {
            let r = Body::default()
                .u16(c.id)
                .u16(c.schema)
                .string(c.topic)
                .string("cdr")
                .group(|m| {
                    for (k, v) in &c.metadata {
                        m.string(k).string(v);
                    }
                })
                .record(CHANNEL);
            w.put(&r)?;
            w.channels.push(r);
        }
        Ok(w)
    }

    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.out.write_all(bytes)?;
        self.crc.update(bytes);
        self.position += bytes.len() as u64;
        Ok(())
    }

    fn count(&mut self, channel: u16, time: u64) {
        *self.counts.entry(channel).or_default() += 1;
        self.times = Some(span(self.times, time));
    }

    /// A message record's opcode, length and fields before its data, onto `r`.
    fn message_head(r: &mut Vec<u8>, channel: u16, sequence: u32, time: u64, data_len: u64) {
        r.push(MESSAGE);
        r.extend_from_slice(&(22 + data_len).to_le_bytes());
        r.extend_from_slice(&channel.to_le_bytes());
        r.extend_from_slice(&sequence.to_le_bytes());
        r.extend_from_slice(&time.to_le_bytes());
        r.extend_from_slice(&time.to_le_bytes());
    }

    /// A small message, into the open chunk (closed once it is full).
    pub fn message(
        &mut self,
        channel: u16,
        sequence: u32,
        time: u64,
        data: &[u8],
    ) -> std::io::Result<()> {
        let c = &mut self.chunk;
        let offset = c.records.len() as u64;
        Self::message_head(&mut c.records, channel, sequence, time, data.len() as u64);
        c.records.extend_from_slice(data);
        c.times = Some(span(c.times, time));
        c.index.entry(channel).or_default().push((time, offset));
        self.count(channel, time);
        if self.chunk.records.len() >= CHUNK_BYTES {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// A message whose data are `parts` end to end, streamed into a chunk of its own.
    pub fn streamed_message(
        &mut self,
        channel: u16,
        sequence: u32,
        time: u64,
        parts: &mut [Part],
    ) -> std::io::Result<()> {
        self.close_chunk()?;
        let mut data_len = 0;
        for p in parts.iter_mut() {
            data_len += p.len()?;
        }
        let mut head = Vec::with_capacity(31);
        Self::message_head(&mut head, channel, sequence, time, data_len);
        let records_len = head.len() as u64 + data_len;
        let mut crc = crc32fast::Hasher::new();
        crc.update(&head);
        for p in parts.iter_mut() {
            p.each(&mut |b| {
                crc.update(b);
                Ok(())
            })?;
        }
        let offset = self.position;
        let mut chunk_head = Body::default();
        chunk_head
            .u64(time)
            .u64(time)
            .u64(records_len)
            .u32(crc.finalize())
            .string("")
            .u64(records_len);
        let body_len = chunk_head.0.len() as u64 + records_len;
        let mut opening = vec![CHUNK];
        opening.extend_from_slice(&body_len.to_le_bytes());
        opening.extend_from_slice(&chunk_head.0);
        self.put(&opening)?;
        self.put(&head)?;
        for p in parts.iter_mut() {
            p.each(&mut |b| self.put(b))?;
        }
        self.count(channel, time);
        let index = BTreeMap::from([(channel, vec![(time, 0)])]);
        self.indexes(offset, 9 + body_len, (time, time), records_len, index)
    }

    /// Writes the open chunk, if it holds anything, and its message indexes.
    fn close_chunk(&mut self) -> std::io::Result<()> {
        let chunk = std::mem::take(&mut self.chunk);
        let Some(times) = chunk.times else {
            return Ok(());
        };
        let offset = self.position;
        let size = chunk.records.len() as u64;
        let mut body = Body::default();
        body.u64(times.0)
            .u64(times.1)
            .u64(size)
            .u32(crc32fast::hash(&chunk.records))
            .string("")
            .u64(size);
        body.0.extend_from_slice(&chunk.records);
        let record = body.record(CHUNK);
        self.put(&record)?;
        self.indexes(offset, record.len() as u64, times, size, chunk.index)
    }

    fn indexes(
        &mut self,
        offset: u64,
        length: u64,
        (start, end): (u64, u64),
        size: u64,
        index: BTreeMap<u16, Vec<(u64, u64)>>,
    ) -> std::io::Result<()> {
        let first = self.position;
        let mut index_offsets = Vec::new();
        for (channel, entries) in index {
            index_offsets.push((channel, self.position));
            let r = Body::default()
                .u16(channel)
                .group(|a| {
                    for (t, o) in entries {
                        a.u64(t).u64(o);
                    }
                })
                .record(MESSAGE_INDEX);
            self.put(&r)?;
        }
        self.chunks.push(ChunkIndex {
            start,
            end,
            offset,
            length,
            index_offsets,
            index_length: self.position - first,
            size,
        });
        Ok(())
    }

    /// The output, for a new start after a restart.
    pub fn into_inner(self) -> W {
        self.out
    }

    /// Closes the file: the last chunk, the data end, the summary and the footer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.close_chunk()?;
        let data_crc = std::mem::take(&mut self.crc).finalize();
        self.put(&Body::default().u32(data_crc).record(DATA_END))?;
        let summary_start = self.position;
        self.crc = crc32fast::Hasher::new();
        let mut groups = Vec::new();
        let schemas = std::mem::take(&mut self.schemas);
        let channels = std::mem::take(&mut self.channels);
        let (schema_count, channel_count) = (schemas.len() as u16, channels.len() as u32);
        for (op, records) in [(SCHEMA, schemas), (CHANNEL, channels)] {
            let start = self.position;
            for r in &records {
                self.put(r)?;
            }
            groups.push((op, start, self.position - start));
        }
        let (first, last) = self.times.unwrap_or((0, 0));
        let counts = std::mem::take(&mut self.counts);
        let stats = Body::default()
            .u64(counts.values().sum())
            .u16(schema_count)
            .u32(channel_count)
            .u32(0)
            .u32(0)
            .u32(self.chunks.len() as u32)
            .u64(first)
            .u64(last)
            .group(|m| {
                for (c, n) in &counts {
                    m.u16(*c).u64(*n);
                }
            })
            .record(STATISTICS);
        let start = self.position;
        self.put(&stats)?;
        groups.push((STATISTICS, start, self.position - start));
        let start = self.position;
        for c in std::mem::take(&mut self.chunks) {
            let r = Body::default()
                .u64(c.start)
                .u64(c.end)
                .u64(c.offset)
                .u64(c.length)
                .group(|m| {
                    for (ch, o) in &c.index_offsets {
                        m.u16(*ch).u64(*o);
                    }
                })
                .u64(c.index_length)
                .string("")
                .u64(c.size)
                .u64(c.size)
                .record(CHUNK_INDEX);
            self.put(&r)?;
        }
        groups.push((CHUNK_INDEX, start, self.position - start));
        let offsets_start = self.position;
        for (op, start, len) in groups {
            let r = Body::default()
                .u8(op)
                .u64(start)
                .u64(len)
                .record(SUMMARY_OFFSET);
            self.put(&r)?;
        }
        let mut footer = Body::default();
        footer.u64(summary_start).u64(offsets_start);
        let mut opening = vec![FOOTER];
        opening.extend_from_slice(&20u64.to_le_bytes());
        opening.extend_from_slice(&footer.0);
        self.put(&opening)?;
        let summary_crc = std::mem::take(&mut self.crc).finalize();
        self.put(&summary_crc.to_le_bytes())?;
        self.put(MAGIC)?;
        Ok(self.out)
    }
}

fn span(times: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    times.map_or((t, t), |(a, b)| (a.min(t), b.max(t)))
}
