//! The Slurm backend: job scripts written to a work directory, submitted with `sbatch`, one job
//! array per solve step, each step depending on the previous one (`afterok`).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;
use serde::Deserialize;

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

/// Write `submit.sh` (the chain of `sbatch` calls, for a person to resubmit) next to the scripts.
pub fn write_submit_script(dir: &Path, scripts: &[JobScript]) -> anyhow::Result<PathBuf> {
    let mut text = String::from(
        "#!/bin/bash\n# Submit the chain again: each job depends on the previous one (afterok).\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\nprev=\n",
    );
    for s in scripts {
        let name = s.path.file_name().expect("script name").to_string_lossy();
        text.push_str(&format!(
            "prev=$(sbatch --parsable --kill-on-invalid-dep=yes ${{prev:+--dependency=afterok:$prev}} {name})\necho \"{name}: job $prev\"\n"
        ));
    }
    let path = dir.join("submit.sh");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Submit the scripts in order, each depending on the previous (`afterok`); the last one with
/// `sbatch --wait` when `wait`. Returns the job ids.
pub fn submit_chain(scripts: &[JobScript], wait: bool) -> anyhow::Result<Vec<String>> {
    let mut ids: Vec<String> = Vec::new();
    for (i, s) in scripts.iter().enumerate() {
        let mut cmd = Command::new("sbatch");
        cmd.arg("--parsable").arg("--kill-on-invalid-dep=yes");
        if let Some(prev) = ids.last() {
            cmd.arg(format!("--dependency=afterok:{prev}"));
        }
        let last = i + 1 == scripts.len();
        if last && wait {
            cmd.arg("--wait");
        }
        cmd.arg(&s.path);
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
                s.path.display(),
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
            s.path.display()
        );
        eprintln!(
            "submitted {} as job {id}{}",
            s.path.display(),
            s.array.map_or(String::new(), |n| format!(" ({n} tasks)"))
        );
        ids.push(id);
    }
    Ok(ids)
}
