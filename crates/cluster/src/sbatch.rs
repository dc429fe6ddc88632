//! Slurm's commands: job scripts (written to a temporary name, renamed), `submit.sh`, `sbatch`
//! with `afterok` dependencies, `scancel`, and `squeue`'s listing.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;

use crate::error::{ClusterError, Result, io};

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
    /// `--mem` (Slurm's format, e.g. `12G`); default: each job's own estimate.
    pub mem: Option<String>,
    /// `--cpus-per-task`; also the worker's threads.
    pub cpus_per_task: Option<usize>,
    /// Further `#SBATCH` options, verbatim (e.g. `--qos=normal`).
    #[serde(default)]
    pub extra: Vec<String>,
}

impl SbatchOptions {
    /// Read a TOML file of sbatch options.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(io("reading sbatch options", path))?;
        toml::from_str(&text).map_err(|e| ClusterError::SbatchOptions {
            path: path.to_path_buf(),
            message: e.to_string(),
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
) -> Result<JobScript> {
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
    write_atomically(path, &text)?;
    Ok(JobScript {
        path: path.to_path_buf(),
        array,
    })
}

/// Writes `text` to a temporary file next to `path`, then renames it (`casx_mdp::atomic`).
pub(crate) fn write_atomically(path: &Path, text: &str) -> Result<()> {
    casx_mdp::atomic::write(path, text.as_bytes()).map_err(io("writing", path))
}

/// Write `submit.sh` (the `sbatch` calls, for a person to resubmit) next to the scripts: each
/// job after the jobs at the indices in its list (`afterok`), which come before it.
pub fn write_submit_script(dir: &Path, jobs: &[(JobScript, Vec<usize>)]) -> Result<PathBuf> {
    let mut text = String::from(
        "#!/bin/bash\n# Submit the jobs again: each starts once the jobs it names have succeeded (afterok);\n# a failed job cancels the jobs after it (--kill-on-invalid-dep).\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n",
    );
    for (i, (script, after)) in jobs.iter().enumerate() {
        let name = script
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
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
    write_atomically(&path, &text)?;
    Ok(path)
}

/// Submit one script after the jobs `after` (`afterok`; a failure among them cancels it).
/// Returns the job id.
pub fn submit(script: &JobScript, after: &[String]) -> Result<String> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable").arg("--kill-on-invalid-dep=yes");
    if !after.is_empty() {
        cmd.arg(format!("--dependency=afterok:{}", after.join(":")));
    }
    cmd.arg(&script.path);
    let out = cmd.output().map_err(|source| ClusterError::Spawn {
        program: "sbatch",
        source,
    })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints `jobid[;cluster]`.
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
        return Err(ClusterError::Sbatch {
            script: script.path.clone(),
            status: out.status.to_string(),
            job: (!id.is_empty()).then_some(id),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    if id.is_empty() {
        return Err(ClusterError::NoJobId {
            script: script.path.clone(),
        });
    }
    Ok(id)
}

/// Cancel jobs (`scancel`).
pub fn cancel(ids: &[String]) -> Result<()> {
    if ids.is_empty() {
        return Ok(());
    }
    let out = Command::new("scancel")
        .args(ids)
        .output()
        .map_err(|source| ClusterError::Spawn {
            program: "scancel",
            source,
        })?;
    if !out.status.success() {
        return Err(ClusterError::Command {
            program: "scancel",
            args: ids.join(" "),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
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
pub fn queue(ids: &HashSet<String>) -> Result<Vec<QueuedTask>> {
    let args = ["-h", "-r", "--states=all", "-o", "%F|%K|%T|%r"];
    let out = Command::new("squeue")
        .args(args)
        .output()
        .map_err(|source| ClusterError::Spawn {
            program: "squeue",
            source,
        })?;
    if !out.status.success() {
        return Err(ClusterError::Command {
            program: "squeue",
            args: args.join(" "),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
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

    #[test]
    fn options_from_a_file_are_overridden_by_the_flags_and_bad_keys_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sbatch.toml");
        std::fs::write(
            &path,
            "time = \"01:00:00\"\nmem = \"4G\"\nextra = [\"--qos=x\"]\n",
        )
        .unwrap();
        let options = SbatchOptions::from_file(&path)
            .unwrap()
            .overridden_by(SbatchOptions {
                mem: Some("8G".into()),
                ..SbatchOptions::default()
            });
        assert_eq!(options.time.as_deref(), Some("01:00:00"));
        assert_eq!(options.mem.as_deref(), Some("8G"));
        let directives = options.directives();
        assert!(
            directives.contains("#SBATCH --mem=8G\n#SBATCH --cpus-per-task=1\n#SBATCH --qos=x\n"),
            "{directives}"
        );
        std::fs::write(&path, "memory = \"4G\"\n").unwrap();
        let err = SbatchOptions::from_file(&path).unwrap_err().to_string();
        assert!(
            err.contains("sbatch.toml") && err.contains("memory") && err.contains("expected keys"),
            "{err}"
        );
    }
}
