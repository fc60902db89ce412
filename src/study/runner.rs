//! Running a study's jobs locally: each job a child process of the `iksph` binary (the command
//! `iksph study jobs` prints), a bounded number at a time, skipping every job whose finished
//! output exists, so a stopped study resumes where it stopped.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::StudyError;
use super::jobs::{JobKind, StudySpec};
use super::report::RUN_RECORD;

/// How the local runner runs the jobs.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The `iksph` binary the jobs run with.
    pub exe: PathBuf,
    /// Jobs at a time.
    pub parallel: usize,
    /// Worker threads of each job.
    pub threads: usize,
    /// No progress bar.
    pub quiet: bool,
}

/// What one `iksph study run` did (`study-run.json`).
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    /// Wall time of the run (s).
    pub wall_time_s: f64,
    /// Jobs run.
    pub jobs_run: usize,
    /// Jobs skipped because their output had finished earlier.
    pub jobs_skipped: usize,
    /// Jobs that stopped (name, exit code; −1 when killed by a signal), their logs under `logs/`.
    pub jobs_failed: Vec<(String, i32)>,
    /// Jobs not started because the run was interrupted.
    pub jobs_not_started: usize,
    /// Jobs at a time.
    pub parallel_jobs: usize,
    /// Threads of each job.
    pub threads_per_job: usize,
}

/// Runs every unfinished job of `spec` in the study directory `dir`.
pub fn run(spec: &StudySpec, dir: &Path, options: &RunOptions) -> Result<RunRecord, StudyError> {
    spec.claim(dir)?;
    let started = Instant::now();
    let jobs = spec.jobs()?;
    let pending: Vec<_> = jobs.iter().filter(|j| !j.output(dir).exists()).collect();
    let skipped = jobs.len() - pending.len();
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| StudyError::io(&logs, e))?;
    let bar = if options.quiet { ProgressBar::hidden() } else { ProgressBar::new(pending.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} jobs, eta {eta} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    if !options.quiet {
        eprintln!(
            "study {}: {} jobs, {skipped} finished earlier (skipped), {} to run",
            dir.display(),
            jobs.len(),
            pending.len()
        );
    }
    let next = AtomicUsize::new(0);
    let failed = Mutex::new(Vec::new());
    let ran = AtomicUsize::new(0);
    let io_error = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..options.parallel.max(1) {
            scope.spawn(|| {
                loop {
                    if crate::protocol::stop_requested() {
                        break;
                    }
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = pending.get(k) else { break };
                    let log_path = logs.join(format!("{}.log", job.name));
                    let status = std::fs::File::create(&log_path).and_then(|log| {
                        let err = log.try_clone()?;
                        let mut command = Command::new(&options.exe);
                        command.args(job.args(dir));
                        if job.kind != JobKind::FemFirstCrack {
                            command.args(["--threads", &options.threads.to_string()]);
                        }
                        command.stdin(Stdio::null()).stdout(log).stderr(err).status()
                    });
                    ran.fetch_add(1, Ordering::SeqCst);
                    match status {
                        Ok(s) if s.success() => bar.set_message(format!("{} done", job.name)),
                        Ok(s) => {
                            failed.lock().expect("not poisoned").push((job.name.clone(), s.code().unwrap_or(-1)));
                            bar.set_message(format!("{} stopped (see {})", job.name, log_path.display()));
                        }
                        Err(e) => {
                            *io_error.lock().expect("not poisoned") =
                                Some(format!("cannot run {} for {}: {e}", options.exe.display(), job.name));
                            break;
                        }
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = io_error.into_inner().expect("not poisoned") {
        return Err(StudyError::Io(e));
    }
    let mut jobs_failed = failed.into_inner().expect("not poisoned");
    jobs_failed.sort();
    let jobs_run = ran.into_inner();
    let record = RunRecord {
        wall_time_s: started.elapsed().as_secs_f64(),
        jobs_run,
        jobs_skipped: skipped,
        jobs_not_started: pending.len() - jobs_run,
        jobs_failed,
        parallel_jobs: options.parallel.max(1),
        threads_per_job: options.threads,
    };
    let path = dir.join(RUN_RECORD);
    let text = serde_json::to_string_pretty(&record).expect("a run record serialises");
    std::fs::write(&path, text).map_err(|e| StudyError::io(&path, e))?;
    Ok(record)
}
