//! Writers of a run's time series, one sample (time `t` \[s\], then every
//! output of the plant in its own units) at a time, in either of two
//! formats:
//!
//! - [`CsvWriter`]: a header line `t,name,...`, then one line per sample,
//!   every value as the shortest decimal that reads back as the same `f64`
//!   (the `zmij` formatter: Schubfach-style shortest round trip, no
//!   allocation per value).
//! - [`NpyWriter`]: a NumPy `.npy` file holding a one-dimensional
//!   structured array, one record per sample, one little-endian `f64` field
//!   per column named as in the CSV header. `numpy.load` reads it in one
//!   call, each column is `a["w"]`, `pandas.DataFrame(a)` makes a table;
//!   the values are the bits the run computed.
//!
//! Both stream: memory does not grow with the number of samples.
//! [`write_behind`] runs either on a second thread, so that formatting the
//! samples overlaps computing them.

use std::io::{self, Seek, SeekFrom, Write};
use std::sync::mpsc;

/// The time series formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeseriesFormat {
    /// Comma-separated text, shortest round-trip decimals ([`CsvWriter`]).
    #[default]
    Csv,
    /// NumPy `.npy`, a structured array of `f64` fields ([`NpyWriter`]).
    Npy,
}

impl TimeseriesFormat {
    /// The file name of the time series in this format
    /// (`timeseries.csv`, `timeseries.npy`).
    #[must_use]
    pub fn file_name(self) -> &'static str {
        match self {
            Self::Csv => "timeseries.csv",
            Self::Npy => "timeseries.npy",
        }
    }
}

/// A time series written as CSV: header `t,name,...`, one line per sample.
pub struct CsvWriter<W: Write> {
    out: W,
    columns: usize,
    number: zmij::Buffer,
}

impl<W: Write> std::fmt::Debug for CsvWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvWriter")
            .field("columns", &self.columns)
            .finish_non_exhaustive()
    }
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header: `t`, then `names` (the plant's outputs).
    ///
    /// # Errors
    /// When `out` fails.
    pub fn new<S: AsRef<str>>(mut out: W, names: &[S]) -> io::Result<Self> {
        out.write_all(b"t")?;
        for name in names {
            out.write_all(b",")?;
            out.write_all(name.as_ref().as_bytes())?;
        }
        out.write_all(b"\n")?;
        Ok(Self {
            out,
            columns: names.len(),
            number: zmij::Buffer::new(),
        })
    }

    /// Writes one sample: time `t` \[s\] and one value per output name.
    ///
    /// # Errors
    /// When `values` does not have one value per name (`InvalidInput`), or
    /// `out` fails.
    pub fn row(&mut self, t: f64, values: &[f64]) -> io::Result<()> {
        if values.len() != self.columns {
            return Err(wrong_width(values.len(), self.columns));
        }
        self.out.write_all(self.number.format(t).as_bytes())?;
        for &v in values {
            self.out.write_all(b",")?;
            self.out.write_all(self.number.format(v).as_bytes())?;
        }
        self.out.write_all(b"\n")
    }

    /// The underlying writer (flush it yourself).
    pub fn into_inner(self) -> W {
        self.out
    }
}

fn wrong_width(got: usize, expected: usize) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("a sample has {got} output values, the header names {expected}"),
    )
}

/// The `.npy` magic string.
const NPY_MAGIC: &[u8] = b"\x93NUMPY";
/// The header (magic, version, length, dictionary) is padded to a multiple
/// of this, as NumPy itself does, so the data is aligned.
const NPY_ALIGN: usize = 64;
/// Digits reserved for the record count in the header's shape, which is
/// rewritten when the series is complete: any `u64` fits.
const NPY_COUNT_DIGITS: usize = 20;

/// A time series written as a NumPy `.npy` structured array: one record
/// per sample, fields `t` and the output names, each `<f8`.
///
/// The header's record count is written when [`finish`](Self::finish) is
/// called (the writer seeks back to it); a file that was not finished
/// claims zero records.
#[derive(Debug)]
pub struct NpyWriter<W: Write + Seek> {
    out: W,
    fields: Vec<String>,
    start: u64,
    header_len: usize,
    records: u64,
    record: Vec<u8>,
}

impl<W: Write + Seek> NpyWriter<W> {
    /// Writes the header for fields `t` and `names` (zero records for now).
    ///
    /// # Errors
    /// When a name is empty or repeated, or is `t` (NumPy refuses such a
    /// dtype), or `out` fails.
    pub fn new<S: AsRef<str>>(mut out: W, names: &[S]) -> io::Result<Self> {
        let mut fields = Vec::with_capacity(names.len() + 1);
        fields.push("t".to_string());
        for name in names {
            let name = name.as_ref();
            if name.is_empty() || fields.iter().any(|f| f == name) {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("output name `{name}` is empty or repeated: not a .npy field name"),
                ));
            }
            fields.push(name.to_string());
        }
        let start = out.stream_position()?;
        let header = npy_header(&fields, 0, None);
        out.write_all(&header)?;
        Ok(Self {
            out,
            header_len: header.len(),
            start,
            records: 0,
            record: Vec::with_capacity(8 * fields.len()),
            fields,
        })
    }

    /// Writes one sample: time `t` \[s\] and one value per output name, the
    /// bits of each `f64` little-endian.
    ///
    /// # Errors
    /// When `values` does not have one value per name (`InvalidInput`), or
    /// `out` fails.
    pub fn row(&mut self, t: f64, values: &[f64]) -> io::Result<()> {
        if values.len() + 1 != self.fields.len() {
            return Err(wrong_width(values.len(), self.fields.len() - 1));
        }
        self.record.clear();
        self.record.extend_from_slice(&t.to_le_bytes());
        for v in values {
            self.record.extend_from_slice(&v.to_le_bytes());
        }
        self.out.write_all(&self.record)?;
        self.records += 1;
        Ok(())
    }

    /// Rewrites the header with the number of records written and returns
    /// the underlying writer, positioned at the end (flush it yourself).
    ///
    /// # Errors
    /// When `out` fails to seek or write.
    pub fn finish(mut self) -> io::Result<W> {
        let header = npy_header(&self.fields, self.records, Some(self.header_len));
        let end = self.out.stream_position()?;
        self.out.seek(SeekFrom::Start(self.start))?;
        self.out.write_all(&header)?;
        self.out.seek(SeekFrom::Start(end))?;
        Ok(self.out)
    }
}

/// The `.npy` header of a structured array of `f64` fields with `records`
/// records: version 1.0 if its length fits 16 bits, else 2.0. Padded with
/// spaces to `len` if given (which must be what `records = 0` gave), else
/// to room for a 20-digit count.
fn npy_header(fields: &[String], records: u64, len: Option<usize>) -> Vec<u8> {
    let mut dict = String::from("{'descr': [");
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            dict.push_str(", ");
        }
        dict.push_str("('");
        for c in f.chars() {
            if c == '\'' || c == '\\' {
                dict.push('\\');
            }
            dict.push(c);
        }
        dict.push_str("', '<f8')");
    }
    dict.push_str("], 'fortran_order': False, 'shape': (");
    let count = records.to_string();
    dict.push_str(&count);
    dict.push_str(",), }");
    // Room for the longest count, so that the final header is as long as
    // the first one.
    let reserve = NPY_COUNT_DIGITS.saturating_sub(count.len());
    let body = dict.len() + reserve + 1; // + '\n'
    let (version, prefix) = if 8 + 2 + body + NPY_ALIGN <= usize::from(u16::MAX) {
        (1u8, 10)
    } else {
        (2u8, 12)
    };
    let total = len.unwrap_or_else(|| (prefix + body).div_ceil(NPY_ALIGN) * NPY_ALIGN);
    let dict_len = total - prefix;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(NPY_MAGIC);
    out.push(version);
    out.push(0);
    if version == 1 {
        // Fits: checked above.
        out.extend_from_slice(&u16::try_from(dict_len).unwrap_or(u16::MAX).to_le_bytes());
    } else {
        out.extend_from_slice(&u32::try_from(dict_len).unwrap_or(u32::MAX).to_le_bytes());
    }
    out.extend_from_slice(dict.as_bytes());
    out.resize(total - 1, b' ');
    out.push(b'\n');
    out
}

/// A `.npy` structured array of `f64` fields read back: field names and
/// the records, row by row. For tests and small tools; reads only what
/// [`NpyWriter`] writes.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyTable {
    /// Field names, `t` first.
    pub fields: Vec<String>,
    /// One vector per record, one value per field.
    pub records: Vec<Vec<f64>>,
}

impl NpyTable {
    /// Parses the bytes of a `.npy` file written by [`NpyWriter`].
    ///
    /// # Errors
    /// `InvalidData` naming what is wrong (magic, version, dtype, length).
    pub fn parse(bytes: &[u8]) -> io::Result<Self> {
        let bad = |what: &str| io::Error::new(io::ErrorKind::InvalidData, what.to_string());
        if bytes.len() < 10 || &bytes[..6] != NPY_MAGIC {
            return Err(bad("not a .npy file (no magic string)"));
        }
        let (len, prefix) = match bytes[6] {
            1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
            2 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            _ => return Err(bad("unsupported .npy version")),
        };
        let dict = bytes
            .get(prefix..prefix + len)
            .and_then(|d| std::str::from_utf8(d).ok())
            .ok_or_else(|| bad(".npy header is truncated or not text"))?;
        if !dict.contains("'fortran_order': False") {
            return Err(bad(".npy array is not in C order"));
        }
        let descr = dict
            .split_once("'descr': [")
            .and_then(|(_, r)| r.split_once("],"))
            .ok_or_else(|| bad(".npy dtype is not a list of fields"))?
            .0;
        let mut fields = Vec::new();
        for part in descr.split("), (") {
            let part = part.trim_start_matches('(').trim_end_matches(')');
            let (name, ty) = part
                .rsplit_once(", ")
                .ok_or_else(|| bad(".npy field is not (name, type)"))?;
            if ty != "'<f8'" {
                return Err(bad(".npy field is not little-endian f64"));
            }
            fields.push(
                name.trim_matches('\'')
                    .replace("\\'", "'")
                    .replace("\\\\", "\\"),
            );
        }
        let count: usize = dict
            .split_once("'shape': (")
            .and_then(|(_, r)| r.split_once(",)"))
            .and_then(|(n, _)| n.trim().parse().ok())
            .ok_or_else(|| bad(".npy shape is not one-dimensional"))?;
        let data = &bytes[prefix + len..];
        let width = 8 * fields.len();
        if width == 0 || count.checked_mul(width) != Some(data.len()) {
            return Err(bad(".npy data length does not match its shape"));
        }
        let records = data
            .chunks_exact(width)
            .map(|r| {
                r.chunks_exact(8)
                    .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
                    .collect()
            })
            .collect();
        Ok(Self { fields, records })
    }
}

/// Rows a [`RowSink`] collects before it hands them to the writer thread
/// (512 rows of 28 values: 112 kB, a few hundred microseconds of
/// formatting).
pub const BATCH_ROWS: usize = 512;

/// Batches in flight between the producer and the writer thread: the
/// memory held is at most `(BATCHES_IN_FLIGHT + 2)` batches.
const BATCHES_IN_FLIGHT: usize = 4;

/// The producer's end of [`write_behind`]: collects rows (time `t` \[s\]
/// and one value per column) into batches for the writer thread.
#[derive(Debug)]
pub struct RowSink {
    width: usize,
    batch: Vec<f64>,
    to_writer: mpsc::SyncSender<Vec<f64>>,
    spare: mpsc::Receiver<Vec<f64>>,
}

impl RowSink {
    /// Adds one row: time `t` \[s\] and `values` (one per column).
    ///
    /// # Errors
    /// `InvalidInput` when `values` does not have one value per column;
    /// `BrokenPipe` when the writer thread has stopped (its own error is
    /// what [`write_behind`] returns as the write's result).
    pub fn push(&mut self, t: f64, values: &[f64]) -> io::Result<()> {
        if values.len() + 1 != self.width {
            return Err(wrong_width(values.len(), self.width - 1));
        }
        self.batch.push(t);
        self.batch.extend_from_slice(values);
        if self.batch.len() >= self.width * BATCH_ROWS {
            self.hand_over()?;
        }
        Ok(())
    }

    /// Sends the rows collected so far to the writer thread.
    fn hand_over(&mut self) -> io::Result<()> {
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.width * BATCH_ROWS));
        let full = std::mem::replace(&mut self.batch, next);
        self.to_writer
            .send(full)
            .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "the writer thread stopped"))
    }
}

/// Runs `produce` on this thread with a [`RowSink`] for rows of `columns`
/// values after the time, and writes every row with `write_row` on a
/// second thread, in the order pushed: the same calls of `write_row` as
/// pushing straight into it, overlapped with the producing.
///
/// Returns what `produce` returned and the writer's result (the first
/// error of `write_row`, after which the sink refuses rows, so that
/// `produce` stops early). The rows of a `produce` that fails are still
/// written up to where it stopped, as when writing in line.
pub fn write_behind<T, E>(
    columns: usize,
    mut write_row: impl FnMut(f64, &[f64]) -> io::Result<()> + Send,
    produce: impl FnOnce(&mut RowSink) -> Result<T, E>,
) -> (Result<T, E>, io::Result<()>) {
    let width = columns + 1;
    std::thread::scope(|scope| {
        let (to_writer, batches) = mpsc::sync_channel::<Vec<f64>>(BATCHES_IN_FLIGHT);
        let (recycle, spare) = mpsc::channel::<Vec<f64>>();
        let writer = scope.spawn(move || -> io::Result<()> {
            for mut batch in batches {
                for row in batch.chunks_exact(width) {
                    write_row(row[0], &row[1..])?;
                }
                batch.clear();
                // The producer may be gone: then the batch is not needed.
                let _ = recycle.send(batch);
            }
            Ok(())
        });
        let mut sink = RowSink {
            width,
            batch: Vec::with_capacity(width * BATCH_ROWS),
            to_writer,
            spare,
        };
        let produced = produce(&mut sink);
        let last = if sink.batch.is_empty() {
            Ok(())
        } else {
            sink.hand_over()
        };
        // Closing the channel ends the writer's loop.
        drop(sink);
        let written = match writer.join() {
            Ok(result) => result.and(last),
            Err(_) => Err(io::Error::other("the writer thread panicked")),
        };
        (produced, written)
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use std::io::Cursor;

    /// A deterministic spread over many magnitudes and both signs, with the
    /// awkward values (zeros, subnormals, extremes, non-finite) included.
    fn values() -> Vec<f64> {
        let mut x = 0.123_456_789_f64;
        let mut v = vec![
            0.0,
            -0.0,
            1.0,
            16625.0,
            1e-4,
            9.99e-5,
            1e16,
            1e300,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            0.1 + 0.2,
        ];
        for _ in 0..3000 {
            x = (x * 7919.0 + 0.271).fract();
            v.push((x - 0.5) * 10f64.powi((x * 600.0) as i32 - 300));
        }
        v
    }

    /// Every value reads back bit for bit from the CSV, in at most 24
    /// characters (sign, 17 significant digits, point, `e-308`).
    #[test]
    fn csv_numbers_round_trip_bit_exact_and_stay_short() {
        let v = values();
        let mut w = CsvWriter::new(Vec::new(), &["a", "b", "c"]).unwrap();
        for r in v.chunks_exact(3) {
            // Four values for three names: refused, nothing written.
            w.row(r[0], &[r[0], r[1], r[2], r[0]]).unwrap_err();
            w.row(r[0], r).unwrap();
        }
        let text = String::from_utf8(w.into_inner()).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,a,b,c"));
        let mut n = 0;
        for (line, r) in lines.zip(v.chunks_exact(3)) {
            let cells: Vec<&str> = line.split(',').collect();
            assert_eq!(cells.len(), 4, "{line}");
            for (cell, want) in cells.iter().zip([r[0], r[0], r[1], r[2]]) {
                assert!(cell.len() <= 24, "{cell}");
                assert_eq!(
                    cell.parse::<f64>().unwrap().to_bits(),
                    want.to_bits(),
                    "{cell}"
                );
            }
            n += 1;
        }
        assert_eq!(n, v.len() / 3);
    }

    /// Non-finite values are written as std writes them (and read back).
    #[test]
    fn csv_writes_non_finite_values_as_std_does() {
        let mut w = CsvWriter::new(Vec::new(), &["x", "y"]).unwrap();
        w.row(f64::NAN, &[f64::INFINITY, f64::NEG_INFINITY])
            .unwrap();
        let text = String::from_utf8(w.into_inner()).unwrap();
        assert_eq!(text, "t,x,y\nNaN,inf,-inf\n");
    }

    /// The .npy file reads back the same field names and the same bits,
    /// and its header is what NumPy expects (aligned, count rewritten).
    #[test]
    fn npy_round_trips_bit_exact_with_the_field_names() {
        let v = values();
        let names = ["z_w", "it's", "w"];
        let mut w = NpyWriter::new(Cursor::new(Vec::new()), &names).unwrap();
        for r in v.chunks_exact(4) {
            w.row(r[0], &r[1..]).unwrap();
        }
        let bytes = w.finish().unwrap().into_inner();
        let len = usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
        assert_eq!((10 + len) % NPY_ALIGN, 0);
        assert_eq!(bytes[9 + len], b'\n');
        let table = NpyTable::parse(&bytes).unwrap();
        assert_eq!(table.fields, ["t", "z_w", "it's", "w"]);
        assert_eq!(table.records.len(), v.len() / 4);
        for (got, want) in table.records.iter().zip(v.chunks_exact(4)) {
            let got: Vec<u64> = got.iter().map(|x| x.to_bits()).collect();
            let want: Vec<u64> = want.iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want);
        }
        let dict = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
        assert!(
            dict.starts_with("{'descr': [('t', '<f8'), ('z_w', '<f8'), ('it\\'s', '<f8')"),
            "{dict}"
        );
        assert!(
            dict.contains(&format!("'shape': ({},)", v.len() / 4)),
            "{dict}"
        );
    }

    /// Repeated or empty names are refused (NumPy would refuse the dtype).
    #[test]
    fn npy_refuses_repeated_field_names() {
        for names in [&["a", "a"][..], &["t"], &[""]] {
            let e = NpyWriter::new(Cursor::new(Vec::new()), names).unwrap_err();
            assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        }
    }

    /// Rows written behind (on the writer thread) are the same bytes as
    /// written in line, over several batches and a partial last one.
    #[test]
    fn rows_written_behind_are_the_rows_written_in_line() {
        let names = ["a", "b", "c"];
        let rows: Vec<(f64, [f64; 3])> = (0..3 * BATCH_ROWS + 17)
            .map(|k| {
                let x = k as f64;
                (x * 1e-3, [x.sin(), -x / 7.0, 1.0 / (x + 0.5)])
            })
            .collect();
        let mut direct = CsvWriter::new(Vec::new(), &names).unwrap();
        for (t, v) in &rows {
            direct.row(*t, v).unwrap();
        }
        let mut behind = CsvWriter::new(Vec::new(), &names).unwrap();
        let (produced, written) = write_behind(
            3,
            |t, v| behind.row(t, v),
            |sink| {
                for (t, v) in &rows {
                    sink.push(*t, v)?;
                }
                Ok::<usize, io::Error>(rows.len())
            },
        );
        assert_eq!(produced.unwrap(), rows.len());
        written.unwrap();
        assert_eq!(behind.into_inner(), direct.into_inner());
    }

    /// A writer that fails (a full disk) stops the producer at its next
    /// hand-over and its own error is the write's result; a row of the
    /// wrong width is refused at the push.
    #[test]
    fn a_failing_writer_stops_the_producer_with_its_error() {
        let mut calls = 0usize;
        let (produced, written) = write_behind(
            2,
            |_, _| {
                calls += 1;
                if calls > 10 {
                    Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"))
                } else {
                    Ok(())
                }
            },
            |sink| {
                assert_eq!(
                    sink.push(0.0, &[1.0]).unwrap_err().kind(),
                    io::ErrorKind::InvalidInput
                );
                let mut pushed = 0usize;
                loop {
                    sink.push(pushed as f64, &[1.0, 2.0])?;
                    pushed += 1;
                    if pushed > 100 * BATCH_ROWS {
                        return Ok(pushed);
                    }
                }
            },
        );
        let stopped: io::Error = produced.unwrap_err();
        assert_eq!(stopped.kind(), io::ErrorKind::BrokenPipe);
        assert_eq!(written.unwrap_err().kind(), io::ErrorKind::StorageFull);
        // The writer stopped at its 11th row: nothing after it was written.
        assert_eq!(calls, 11);
    }
}
