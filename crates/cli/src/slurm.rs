//! The Slurm backend: job scripts written to a directory for a person to read and resubmit,
//! submitted with `sbatch` with `afterok` dependencies (a chain for the sharded solve, a graph
//! for the study), and followed with `squeue`.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;
use clap::Args;
use serde::Deserialize;

/// The sbatch flags shared by the commands with a Slurm backend.
#[derive(Debug, Clone, Default, PartialEq, Args)]
pub struct SbatchFlags {
    /// Slurm: a TOML file of sbatch options (partition, account, time, mem, cpus_per_task, extra).
    #[arg(long, value_name = "FILE.toml")]
    pub sbatch_config: Option<PathBuf>,
    /// Slurm: `--partition`.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm: `--account`.
    #[arg(long)]
    pub account: Option<String>,
    /// Slurm: `--time` (e.g. 02:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// Slurm: `--mem` per job (e.g. 12G; default: estimated for each job).
    #[arg(long)]
    pub mem: Option<String>,
    /// Slurm: `--cpus-per-task` (also each job's threads; default 1).
    #[arg(long)]
    pub cpus_per_task: Option<usize>,
}

impl SbatchFlags {
    /// The options of the TOML file (when given) with the flags' on top.
    pub fn options(&self) -> anyhow::Result<SbatchOptions> {
        let file = match &self.sbatch_config {
            Some(path) => SbatchOptions::from_file(path)?,
            None => SbatchOptions::default(),
        };
        Ok(file.overridden_by(SbatchOptions {
            partition: self.partition.clone(),
            account: self.account.clone(),
            time: self.time.clone(),
            mem: self.mem.clone(),
            cpus_per_task: self.cpus_per_task,
            extra: Vec::new(),
        }))
    }
}

/// sbatch options, from flags or a TOML file (flags win).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SbatchOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--time` (Slurm's format, e.g. `02:00:00`).
    pub time: Option<String>,
    /// `--mem` (Slurm's format, e.g. `12G`); default: the plan's worker memory.
    pub mem: Option<String>,
    /// `--cpus-per-task`; also the worker's `--threads`.
    pub cpus_per_task: Option<usize>,
    /// Further `#SBATCH` options, verbatim (e.g. `--qos=normal`).
    #[serde(default)]
    pub extra: Vec<String>,
}

impl SbatchOptions {
    /// Read a TOML file of sbatch options.
    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading sbatch options {}", path.display()))?;
        toml::from_str(&text).with_context(|| {
            format!(
                "{}: expected keys partition, account, time, mem, cpus_per_task, extra",
                path.display()
            )
        })
    }

    /// `self` with every option set in `over` replaced by it.
    pub fn overridden_by(mut self, over: SbatchOptions) -> Self {
        self.partition = over.partition.or(self.partition);
        self.account = over.account.or(self.account);
        self.time = over.time.or(self.time);
        self.mem = over.mem.or(self.mem);
        self.cpus_per_task = over.cpus_per_task.or(self.cpus_per_task);
        self.extra.extend(over.extra);
        self
    }

    fn directives(&self) -> String {
        let mut out = String::new();
        let mut line = |s: String| {
            out.push_str("#SBATCH ");
            out.push_str(&s);
            out.push('\n');
        };
        if let Some(p) = &self.partition {
            line(format!("--partition={p}"));
        }
        if let Some(a) = &self.account {
            line(format!("--account={a}"));
        }
        if let Some(t) = &self.time {
            line(format!("--time={t}"));
        }
        if let Some(m) = &self.mem {
            line(format!("--mem={m}"));
        }
        line(format!(
            "--cpus-per-task={}",
            self.cpus_per_task.unwrap_or(1)
        ));
        for e in &self.extra {
            line(e.clone());
        }
        out
    }
}

/// Quote a string for a POSIX shell.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// One job script: its file and, for an array, the number of tasks.
#[derive(Debug, Clone)]
pub struct JobScript {
    /// The script file.
    pub path: PathBuf,
    /// Array tasks (`None`: a single job).
    pub array: Option<usize>,
}

/// Write a job script to `path` (temporary name, rename). `command` is the shell command line;
/// an array job gets `$SLURM_ARRAY_TASK_ID` in its environment.
pub fn write_script(
    path: &Path,
    name: &str,
    array: Option<usize>,
    log: &Path,
    options: &SbatchOptions,
    command: &str,
) -> anyhow::Result<JobScript> {
    let mut text = String::from("#!/bin/bash\n");
    text.push_str(&format!("#SBATCH --job-name={name}\n"));
    if let Some(n) = array {
        text.push_str(&format!("#SBATCH --array=0-{}\n", n - 1));
    }
    text.push_str(&format!("#SBATCH --output={}\n", log.display()));
    text.push_str(&options.directives());
    text.push_str("set -euo pipefail\n");
    text.push_str(command);
    text.push('\n');
    let dir = path.parent().context("script path has no directory")?;
    let mut temp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a script in {}", dir.display()))?;
    std::io::Write::write_all(&mut temp, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    temp.persist(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(JobScript {
        path: path.to_path_buf(),
        array,
    })
}

/// Write `submit.sh` (the `sbatch` calls, for a person to resubmit) next to the scripts: each
/// job after the jobs at the indices in its list (`afterok`), which come before it.
pub fn write_submit_script(
    dir: &Path,
    jobs: &[(JobScript, Vec<usize>)],
) -> anyhow::Result<PathBuf> {
    let mut text = String::from(
        "#!/bin/bash\n# Submit the jobs again: each starts once the jobs it names have succeeded (afterok);\n# a failed job cancels the jobs after it (--kill-on-invalid-dep).\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n",
    );
    for (i, (script, after)) in jobs.iter().enumerate() {
        let name = script
            .path
            .file_name()
            .expect("script name")
            .to_string_lossy();
        let dependency = if after.is_empty() {
            String::new()
        } else {
            let ids: Vec<String> = after.iter().map(|a| format!("$job{a}")).collect();
            format!(" --dependency=afterok:{}", ids.join(":"))
        };
        text.push_str(&format!(
            "job{i}=$(sbatch --parsable --kill-on-invalid-dep=yes{dependency} {name}); job{i}=${{job{i}%%;*}}\necho \"{name}: job $job{i}\"\n"
        ));
    }
    let path = dir.join("submit.sh");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Submit one script after the jobs `after` (`afterok`; a failure among them cancels it), with
/// `sbatch --wait` when `wait`. Returns the job id.
pub fn submit(script: &JobScript, after: &[String], wait: bool) -> anyhow::Result<String> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable").arg("--kill-on-invalid-dep=yes");
    if !after.is_empty() {
        cmd.arg(format!("--dependency=afterok:{}", after.join(":")));
    }
    if wait {
        cmd.arg("--wait");
    }
    cmd.arg(&script.path);
    let out = cmd.output().with_context(|| {
        "running `sbatch` (is Slurm installed and on PATH? scripts/slurm-local.sh starts a single-node cluster)"
    })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints `jobid[;cluster]`; with `--wait` sbatch prints the id, then waits.
    let id = stdout
        .lines()
        .next()
        .unwrap_or("")
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_string();
    if !out.status.success() {
        anyhow::bail!(
            "sbatch {} failed ({}){}: {}",
            script.path.display(),
            out.status,
            if id.is_empty() {
                String::new()
            } else {
                format!(" for job {id}")
            },
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    anyhow::ensure!(
        !id.is_empty(),
        "sbatch {} printed no job id",
        script.path.display()
    );
    Ok(id)
}

/// Submit the scripts in order, each depending on the previous (`afterok`); the last one with
/// `sbatch --wait` when `wait`. Returns the job ids.
pub fn submit_chain(scripts: &[JobScript], wait: bool) -> anyhow::Result<Vec<String>> {
    let mut ids: Vec<String> = Vec::new();
    for (i, s) in scripts.iter().enumerate() {
        let after: Vec<String> = ids.last().cloned().into_iter().collect();
        let id = submit(s, &after, wait && i + 1 == scripts.len())?;
        eprintln!(
            "submitted {} as job {id}{}",
            s.path.display(),
            s.array.map_or(String::new(), |n| format!(" ({n} tasks)"))
        );
        ids.push(id);
    }
    Ok(ids)
}

/// Cancel jobs (`scancel`); what could not be cancelled is returned as the error.
pub fn cancel(ids: &[String]) -> anyhow::Result<()> {
    if ids.is_empty() {
        return Ok(());
    }
    let out = Command::new("scancel")
        .args(ids)
        .output()
        .context("running `scancel`")?;
    anyhow::ensure!(
        out.status.success(),
        "scancel {} failed: {}",
        ids.join(" "),
        String::from_utf8_lossy(&out.stderr).trim()
    );
    Ok(())
}

/// One task (or job) as `squeue` lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct QueuedTask {
    /// The id `sbatch` returned (an array's job id for each of its tasks).
    pub job: String,
    /// The array task id (`None` for a job that is not an array).
    pub task: Option<usize>,
    /// Slurm's state (`PENDING`, `RUNNING`, `COMPLETED`, `FAILED`, ...).
    pub state: String,
    /// Slurm's reason (`Dependency`, `NonZeroExitCode`, ...).
    pub reason: String,
}

impl QueuedTask {
    /// Not yet ended.
    pub fn is_active(&self) -> bool {
        matches!(
            self.state.as_str(),
            "PENDING"
                | "RUNNING"
                | "CONFIGURING"
                | "COMPLETING"
                | "SUSPENDED"
                | "REQUEUED"
                | "REQUEUE_HOLD"
                | "REQUEUE_FED"
                | "RESIZING"
                | "SIGNALING"
                | "STAGE_OUT"
                | "STOPPED"
        ) && self.reason != "DependencyNeverSatisfied"
    }

    /// Ended without success (failed, cancelled, out of time or memory, or waiting on a
    /// dependency that failed).
    pub fn has_failed(&self) -> bool {
        !self.is_active() && self.state != "COMPLETED"
    }
}

/// The tasks of the jobs `ids` that `squeue` still lists (every state: Slurm keeps an ended job
/// for `MinJobAge` seconds, then forgets it, so an absent job has ended one way or the other).
/// Lists every job and filters here: `squeue -j` refuses ids it has forgotten.
pub fn queue(ids: &HashSet<String>) -> anyhow::Result<Vec<QueuedTask>> {
    let out = Command::new("squeue")
        .args(["-h", "-r", "--states=all", "-o", "%F|%K|%T|%r"])
        .output()
        .context("running `squeue`")?;
    anyhow::ensure!(
        out.status.success(),
        "squeue failed: {}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
    Ok(parse_queue(&String::from_utf8_lossy(&out.stdout), ids))
}

fn parse_queue(text: &str, ids: &HashSet<String>) -> Vec<QueuedTask> {
    text.lines()
        .filter_map(|line| {
            let mut fields = line.trim().split('|');
            let job = fields.next()?.to_string();
            if !ids.contains(&job) {
                return None;
            }
            let task = fields.next()?.parse().ok();
            let state = fields.next()?.to_string();
            let reason = fields.next().unwrap_or("").to_string();
            Some(QueuedTask {
                job,
                task,
                state,
                reason,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_lines_of_other_jobs_are_left_out_and_states_are_read() {
        let ids: HashSet<String> = ["201".to_string(), "202".to_string()].into();
        let text = "200|N/A|COMPLETED|None\n201|0|FAILED|NonZeroExitCode\n201|1|RUNNING|None\n202|N/A|PENDING|DependencyNeverSatisfied\n";
        let tasks = parse_queue(text, &ids);
        assert_eq!(tasks.len(), 3);
        assert_eq!(tasks[0].task, Some(0));
        assert!(tasks[0].has_failed() && !tasks[0].is_active());
        assert!(tasks[1].is_active() && !tasks[1].has_failed());
        assert_eq!(tasks[2].task, None);
        // A job whose dependency failed will never run: it has ended.
        assert!(tasks[2].has_failed());
    }

    #[test]
    fn the_submit_script_names_each_jobs_dependencies() {
        let dir = tempfile::tempdir().unwrap();
        let job = |name: &str| JobScript {
            path: dir.path().join(name),
            array: None,
        };
        let path = write_submit_script(
            dir.path(),
            &[
                (job("a.sbatch"), vec![]),
                (job("b.sbatch"), vec![]),
                (job("c.sbatch"), vec![0, 1]),
            ],
        )
        .unwrap();
        let text = std::fs::read_to_string(path).unwrap();
        assert!(
            text.contains("job0=$(sbatch --parsable --kill-on-invalid-dep=yes a.sbatch)"),
            "{text}"
        );
        assert!(
            text.contains("--dependency=afterok:$job0:$job1 c.sbatch"),
            "{text}"
        );
    }
}
