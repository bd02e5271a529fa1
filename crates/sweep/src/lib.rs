//! # railwear-sweep
//!
//! Studies over irregularity seeds and parameters, cut into deterministic,
//! independent cases that run on whatever engine the user has: all cores of
//! one machine (rayon), a Slurm job array (one shard per task), or a Dask
//! cluster (through the Python package).
//!
//! A study (TOML, [`Study::from_toml`]) names a base (a model family for a
//! `claims` study, a scenario for a `simulate` study), the irregularity
//! seeds, the parameters varied (lists, grids, or seeded random draws inside
//! ranges) and what each case records (the claims' margins and E7's optimum,
//! or window statistics of a run's summary). Its cases are numbered in a
//! fixed order; case `id` and its result are a pure function of the study
//! and `id` ([`Study::case`], [`Study::evaluate`]), the same bit for bit on
//! any machine, process or thread.
//!
//! Each case gives one [`Record`], a line of JSON appended to
//! `DIR/records-I-of-N.jsonl` and synced before the next is written. A rerun
//! into the same directory skips the cases whose records are complete and
//! drops any half-written one ([`run`]); [`gather`] gathers the records of
//! one or more directories (the shards of a job array) into the
//! case-ordered table ([`table`]), refusing missing and duplicated cases.
//!
//! ```
//! let study = railwear_sweep::Study::from_toml(r#"
//! name = "two-seeds"
//! [base]
//! family = "paper"
//! [evaluate]
//! kind = "claims"
//! record = ["c1", "c2"]
//! [seeds]
//! from = 1
//! to = 2
//! [[vary]]
//! key = "track.mass"
//! values = [190.0, 210.0]
//! "#)?;
//! assert_eq!(study.len(), 4);
//! // Seeds outermost: case 1 is seed 1 with the second track mass.
//! let case = study.case(1)?;
//! assert_eq!((case.seed, case.params[0]), (Some(1), 210.0));
//! # Ok::<(), railwear_sweep::SweepError>(())
//! ```

mod record;
mod study;
mod summary;

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub use record::{Record, in_case_order, present_in_case_order, table};
pub use study::{
    Base, CLAIM_QUANTITIES, Case, Evaluate, Grid, Kind, MAX_CASES, SIMULATE_STATISTICS, Seeds,
    Study, StudyFile, Vary,
};
pub use summary::{Z95, spearman, summary, wilson};

/// The copy of the study a run keeps in its output directory.
pub const STUDY_FILE: &str = "study.toml";
/// The merged table.
pub const TABLE_FILE: &str = "table.csv";
/// The summary.
pub const SUMMARY_FILE: &str = "summary.md";

/// Why a sweep could not run or merge.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The study file does not parse.
    #[error("study file: {0}")]
    Toml(String),
    /// A key of the study has an invalid value.
    #[error("study key `{key}`: {reason}")]
    Study {
        /// The key.
        key: String,
        /// What is wrong and what is valid.
        reason: String,
    },
    /// A case id past the study's cases.
    #[error("case {id} is out of range: the study has {cases} cases (0..{cases})")]
    NoSuchCase {
        /// The id asked for.
        id: usize,
        /// The study's number of cases.
        cases: usize,
    },
    /// A shard that is not `I/N` with `1 <= I <= N`.
    #[error("shard `{0}`: expected I/N with 1 <= I <= N (such as 3/8)")]
    Shard(String),
    /// A case's model or run failed (kept in its record).
    #[error("{0}")]
    Case(String),
    /// A record line that is not a complete record of the study.
    #[error("record: {0}")]
    Record(String),
    /// Records or a study copy of another study.
    #[error(
        "the directory holds another study (digest {found}, this study is {expected}): use another directory"
    )]
    OtherStudy {
        /// The digest found.
        found: String,
        /// The study's digest.
        expected: String,
    },
    /// Cases without a record.
    #[error("cases without a record: {0}")]
    Missing(String),
    /// Cases with more than one record.
    #[error("cases with more than one record: {0}")]
    Duplicated(String),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
    /// The worker threads could not be set up.
    #[error("worker threads: {0}")]
    Worker(String),
}

fn io(path: &Path, e: &std::io::Error) -> SweepError {
    SweepError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Shard `index` of `count` (1-based, as Slurm's array task ids usually
/// are): the cases whose id is `index - 1` modulo `count`. Round robin, so
/// that every shard gets a like share of the seeds and of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, `1..=count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole study.
    pub const ALL: Self = Self { index: 1, count: 1 };

    /// Shard `I/N`.
    ///
    /// # Errors
    /// [`SweepError::Shard`] unless `1 <= I <= N`.
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Shard(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether case `id` is in this shard.
    #[must_use]
    pub fn contains(&self, id: usize) -> bool {
        id % self.count == self.index - 1
    }

    /// This shard's case ids out of `cases`, in order.
    #[must_use]
    pub fn cases(&self, cases: usize) -> Vec<usize> {
        (self.index - 1..cases).step_by(self.count).collect()
    }

    /// The shard's records file, `records-I-of-N.jsonl`.
    #[must_use]
    pub fn file_name(&self) -> String {
        format!("records-{}-of-{}.jsonl", self.index, self.count)
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunReport {
    /// Cases of the shard.
    pub cases: usize,
    /// Cases found finished (complete records) and skipped.
    pub skipped: usize,
    /// Cases run now.
    pub ran: usize,
    /// Record lines dropped as incomplete (a run killed while writing) or
    /// repeated; their cases ran again.
    pub dropped: usize,
}

/// Reads the records of `study` in `path`: the complete lines, in file
/// order. A final line without its newline is a record whose writing was
/// interrupted and is never trusted; with `lenient`, complete lines that do
/// not parse are dropped too (and counted), otherwise they are an error.
fn read_records(
    study: &Study,
    path: &Path,
    lenient: bool,
) -> Result<(Vec<Record>, usize), SweepError> {
    let text = match fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(e) => return Err(io(path, &e)),
    };
    let mut records = Vec::new();
    let mut dropped = 0;
    let mut lines = text.split(|b| *b == b'\n').collect::<Vec<_>>();
    // The piece after the last newline: empty, or an interrupted record.
    if let Some(tail) = lines.pop()
        && !tail.is_empty()
    {
        dropped += 1;
    }
    for (n, line) in lines.iter().enumerate() {
        let parsed = std::str::from_utf8(line)
            .map_err(|e| SweepError::Record(e.to_string()))
            .and_then(|l| Record::from_line(study, l));
        match parsed {
            Ok(r) => records.push(r),
            Err(e @ SweepError::OtherStudy { .. }) => return Err(e),
            Err(_) if lenient => dropped += 1,
            Err(e) => {
                return Err(SweepError::Record(format!(
                    "{} line {}: {e}",
                    path.display(),
                    n + 1
                )));
            }
        }
    }
    Ok((records, dropped))
}

/// Keeps the study's copy in `dir`: writes it if absent, else checks that it
/// is the same study.
fn keep_study(study: &Study, text: &str, dir: &Path) -> Result<(), SweepError> {
    let path = dir.join(STUDY_FILE);
    match fs::read_to_string(&path) {
        Ok(existing) => {
            let other = Study::from_toml(&existing)?;
            if other.digest() != study.digest() {
                return Err(SweepError::OtherStudy {
                    found: other.digest().to_string(),
                    expected: study.digest().to_string(),
                });
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            railwear_paper::write_atomic(&path, text.as_bytes()).map_err(|e| io(&path, &e))
        }
        Err(e) => Err(io(&path, &e)),
    }
}

/// Runs shard `shard` of `study` (whose text is `text`, kept as
/// `DIR/study.toml`) into `dir` on `threads` threads (0: one per core),
/// appending one record per case to `DIR/records-I-of-N.jsonl`, each synced
/// to disk before the next. Cases with a complete record there are skipped;
/// an interrupted or repeated record is dropped (the file is rewritten
/// without it, atomically) and its case runs again. `progress(done, total)`
/// is called after each case. For the whole study ([`Shard::ALL`]) the
/// table and the summary are written at the end ([`write_outputs`]).
///
/// # Errors
/// A directory holding another study, records that cannot be read or
/// written, or worker threads that cannot be set up.
pub fn run(
    study: &Study,
    text: &str,
    dir: &Path,
    shard: Shard,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<RunReport, SweepError> {
    use rayon::prelude::*;
    fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
    keep_study(study, text, dir)?;
    let path = dir.join(shard.file_name());
    let (found, mut dropped) = read_records(study, &path, true)?;
    let mut done = vec![false; study.len()];
    let mut kept = Vec::with_capacity(found.len());
    for r in found {
        if shard.contains(r.case) && !done[r.case] {
            done[r.case] = true;
            kept.push(r);
        } else {
            dropped += 1;
        }
    }
    if dropped > 0 {
        let mut clean = String::new();
        for r in &kept {
            clean.push_str(&r.to_line(study));
            clean.push('\n');
        }
        railwear_paper::write_atomic(&path, clean.as_bytes()).map_err(|e| io(&path, &e))?;
    }
    let todo: Vec<usize> = shard
        .cases(study.len())
        .into_iter()
        .filter(|&id| !done[id])
        .collect();
    let total = shard.cases(study.len()).len();
    let skipped = total - todo.len();
    let file = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| io(&path, &e))?;
    let sink = Mutex::new((file, skipped));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::Worker(e.to_string()))?;
    progress(skipped, total);
    pool.install(|| {
        todo.par_iter().try_for_each(|&id| {
            let record = study.evaluate(id)?;
            let mut line = record.to_line(study);
            line.push('\n');
            let mut guard = sink
                .lock()
                .map_err(|_| SweepError::Worker("a worker panicked while writing".into()))?;
            let (file, count) = &mut *guard;
            // One write of the whole line, synced: a kill leaves at most
            // this line half-written, which a rerun drops.
            file.write_all(line.as_bytes())
                .and_then(|()| file.sync_data())
                .map_err(|e| io(&path, &e))?;
            *count += 1;
            progress(*count, total);
            Ok::<(), SweepError>(())
        })
    })?;
    if shard == Shard::ALL {
        write_outputs(&[dir.to_path_buf()], dir, false)?;
    }
    Ok(RunReport {
        cases: total,
        skipped,
        ran: todo.len(),
        dropped,
    })
}

/// The study and every record of the directories `dirs` (each with its
/// `study.toml` and `records-*.jsonl` files). Interrupted final lines are
/// not trusted (their cases count as missing); any other line that is not a
/// record of the study is an error.
///
/// # Errors
/// Directories of different studies, unreadable or corrupt records.
pub fn gather(dirs: &[PathBuf]) -> Result<(Study, String, Vec<Record>), SweepError> {
    let mut study: Option<(Study, String)> = None;
    let mut records = Vec::new();
    for dir in dirs {
        let path = dir.join(STUDY_FILE);
        let text = fs::read_to_string(&path).map_err(|e| io(&path, &e))?;
        let this = Study::from_toml(&text)?;
        if let Some((s, _)) = &study
            && s.digest() != this.digest()
        {
            return Err(SweepError::OtherStudy {
                found: this.digest().to_string(),
                expected: s.digest().to_string(),
            });
        }
        let s = &study.get_or_insert((this, text)).0;
        let mut files: Vec<PathBuf> = fs::read_dir(dir)
            .map_err(|e| io(dir, &e))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("records-") && n.ends_with(".jsonl"))
            })
            .collect();
        files.sort();
        for f in files {
            records.extend(read_records(s, &f, false)?.0);
        }
    }
    let (s, text) = study.ok_or_else(|| SweepError::Record("no directory to merge".into()))?;
    Ok((s, text, records))
}

/// Merges the records of `dirs` and writes the table and the summary into
/// `out` (each atomically). Returns the table. With `partial`, cases not
/// (yet) recorded are left out and the summary says how many cases it
/// covers: for a look at a study still running, never its result.
///
/// # Errors
/// As [`gather`], [`SweepError::Duplicated`] when a case has more than one
/// record, and [`SweepError::Missing`] (unless `partial`) when a case has
/// none; then nothing is written.
pub fn write_outputs(dirs: &[PathBuf], out: &Path, partial: bool) -> Result<String, SweepError> {
    let (study, _, records) = gather(dirs)?;
    let ordered = present_in_case_order(&study, &records, partial)?;
    let csv = record::table_of(&study, &ordered);
    let mut md = summary(&study, &ordered);
    if ordered.len() < study.len() {
        md = format!(
            "**Partial**: {} of the study's {} cases recorded so far.\n\n{md}",
            ordered.len(),
            study.len()
        );
    }
    fs::create_dir_all(out).map_err(|e| io(out, &e))?;
    for (name, bytes) in [(TABLE_FILE, csv.as_bytes()), (SUMMARY_FILE, md.as_bytes())] {
        let p = out.join(name);
        railwear_paper::write_atomic(&p, bytes).map_err(|e| io(&p, &e))?;
    }
    Ok(csv)
}

/// The table of records given as JSON lines (one record per line, in any
/// order; what [`Record::to_line`] writes), checked as [`table`] checks.
///
/// # Errors
/// A line that is not a record of `study`, or missing or duplicated cases.
pub fn table_of_lines<'a>(
    study: &Study,
    lines: impl IntoIterator<Item = &'a str>,
) -> Result<String, SweepError> {
    let records = lines
        .into_iter()
        .map(|l| Record::from_line(study, l.trim_end_matches('\n')))
        .collect::<Result<Vec<_>, _>>()?;
    table(study, &records)
}

/// Every case of `study`, evaluated in memory on `threads` threads (0: one
/// per core), in case order: what [`run`] records, without files (for
/// embedding, such as the Python package's local sweep).
///
/// # Errors
/// [`SweepError::Worker`] if the worker threads cannot be set up.
pub fn evaluate_all(study: &Study, threads: usize) -> Result<Vec<Record>, SweepError> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::Worker(e.to_string()))?;
    pool.install(|| {
        (0..study.len())
            .into_par_iter()
            .map(|id| study.evaluate(id))
            .collect()
    })
}
