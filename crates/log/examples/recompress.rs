//! Rewrites the messages of an MCAP log with other chunk settings, to
//! measure what compression costs (issue 19): run it under `/usr/bin/time`
//! for the CPU time (zstd's worker threads included) and read the size it
//! prints.
//!
//! ```text
//! cargo run --release -p perimo-log --example recompress -- \
//!     run.mcap out.mcap zstd 3 0 1048576 500 10
//! ```
//!
//! Arguments: input, output, `none|zstd|lz4`, level (0: the library's
//! default), zstd worker threads (0: compress on the writing thread),
//! chunk size in bytes, flush interval in ms of log time (a chunk closes
//! that long after its first message, as `McapLogger`'s does), and how many
//! times to write the file (the last one is kept).

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::process::ExitCode;

fn run(args: &[String]) -> Result<String, String> {
    let [
        input,
        output,
        compression,
        level,
        threads,
        chunk,
        flush_ms,
        repeat,
    ] = args
    else {
        return Err(
            "usage: recompress IN OUT none|zstd|lz4 LEVEL THREADS CHUNK_BYTES FLUSH_MS REPEAT"
                .into(),
        );
    };
    let num = |s: &str| s.parse::<u64>().map_err(|e| format!("{s}: {e}"));
    let compression = match compression.as_str() {
        "none" => None,
        "zstd" => Some(mcap::Compression::Zstd),
        "lz4" => Some(mcap::Compression::Lz4),
        other => return Err(format!("unknown compression {other}")),
    };
    let level = u32::try_from(num(level)?).map_err(|e| e.to_string())?;
    let threads = u32::try_from(num(threads)?).map_err(|e| e.to_string())?;
    let (chunk, flush_ns, repeat) = (num(chunk)?, num(flush_ms)? * 1_000_000, num(repeat)?);
    let buf = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    let messages: Vec<mcap::Message> = mcap::MessageStream::new(&buf)
        .map_err(|e| e.to_string())?
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let payload: usize = messages.iter().map(|m| m.data.len()).sum();
    for _ in 0..repeat.max(1) {
        let file = std::fs::File::create(output).map_err(|e| format!("{output}: {e}"))?;
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .compression_level(level)
            .compression_threads(threads)
            .chunk_size(Some(chunk))
            .create(BufWriter::new(file))
            .map_err(|e| e.to_string())?;
        let mut ids = BTreeMap::new();
        let mut chunk_start = None;
        for m in &messages {
            let id = match ids.get(&m.channel.id) {
                Some(id) => *id,
                None => {
                    let id = w.add_channel_from(m).map_err(|e| e.to_string())?;
                    ids.insert(m.channel.id, id);
                    id
                }
            };
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            };
            w.write_to_known_channel(&header, &m.data)
                .map_err(|e| e.to_string())?;
            let start = *chunk_start.get_or_insert(m.log_time);
            if m.log_time.saturating_sub(start) >= flush_ns {
                w.flush().map_err(|e| e.to_string())?;
                chunk_start = None;
            }
        }
        w.finish().map_err(|e| e.to_string())?;
    }
    let size = std::fs::metadata(output).map_err(|e| e.to_string())?.len();
    Ok(format!(
        "{} messages, {payload} bytes of payload; {output}: {size} bytes",
        messages.len()
    ))
}

/// The channel (and its schema) of `m` in `w`.
trait AddChannelFrom {
    fn add_channel_from(&mut self, m: &mcap::Message) -> mcap::McapResult<u16>;
}

impl<W: std::io::Write + std::io::Seek> AddChannelFrom for mcap::Writer<W> {
    fn add_channel_from(&mut self, m: &mcap::Message) -> mcap::McapResult<u16> {
        let schema = match &m.channel.schema {
            Some(s) => self.add_schema(&s.name, &s.encoding, &s.data)?,
            None => 0,
        };
        self.add_channel(
            schema,
            &m.channel.topic,
            &m.channel.message_encoding,
            &m.channel.metadata,
        )
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("recompress: {e}");
            ExitCode::FAILURE
        }
    }
}
