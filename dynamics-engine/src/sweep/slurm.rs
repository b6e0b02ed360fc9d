//! The Slurm scripts of a sweep (docs/sweeps.md, "Slurm"): `sweep.sbatch`, a job array of one task per
//! run, `collect.sbatch`, the table once the array has ended, and `submit.sh`, which submits both with the
//! dependency between them. Every path in them is absolute, every argument quoted for `sh`.
use std::path::Path;

/// What the task line of the job array needs.
#[derive(Debug, Clone)]
pub struct SlurmJob<'a> {
    /// The engine binary the tasks run.
    pub engine: &'a Path,
    /// The sweep file the tasks read (the folder's frozen `sweep.json`).
    pub sweep: &'a Path,
    /// The sweep folder.
    pub out: &'a Path,
    pub runs: usize,
    /// Tasks running at once (`%K`).
    pub max_parallel: u32,
    /// The options after `--out DIR` (`--service URL`, the limits, `--no-figures`), one word each.
    pub run_args: Vec<String>,
    pub name: String,
}

/// `s` quoted for `sh`: inside single quotes, a single quote written as `'\''`.
pub fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `s` as one `sh` word: as it is when it holds only letters, digits and `-_./:=,@%+`, else quoted.
pub fn sh_word(s: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "-_./:=,@%+".contains(c);
    if !s.is_empty() && s.chars().all(plain) {
        s.to_string()
    } else {
        sh_quote(s)
    }
}

/// A path, always quoted (a folder may hold spaces).
fn q(p: &Path) -> String {
    sh_quote(&p.to_string_lossy())
}

/// The three scripts: `(sweep.sbatch, collect.sbatch, submit.sh)`.
pub fn scripts(job: &SlurmJob) -> (String, String, String) {
    let logs = job.out.join("slurm");
    let args = job
        .run_args
        .iter()
        .map(|a| sh_word(a))
        .collect::<Vec<_>>()
        .join(" ");
    let array = format!(
        "#!/bin/sh\n\
         #SBATCH --job-name={name}\n\
         #SBATCH --array=0-{last}%{k}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={logs}/run-%A_%a.out\n\
         # One run per task: run SLURM_ARRAY_TASK_ID of the sweep, written to its own runs/NNNN folder.\n\
         exec {engine} sweep {sweep} --index \"$SLURM_ARRAY_TASK_ID\" --out {out} {args}\n",
        name = job.name,
        last = job.runs - 1,
        k = job.max_parallel,
        logs = logs.to_string_lossy(),
        engine = q(job.engine),
        sweep = q(job.sweep),
        out = q(job.out),
    );
    let collect = format!(
        "#!/bin/sh\n\
         #SBATCH --job-name={name}-collect\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --output={logs}/collect-%j.out\n\
         exec {engine} sweep collect {out}\n",
        name = job.name,
        logs = logs.to_string_lossy(),
        engine = q(job.engine),
        out = q(job.out),
    );
    let submit = format!(
        "#!/bin/sh\n\
         # Submit the job array, then the collect step to start once every task has ended (ok or not).\n\
         set -eu\n\
         jobid=$(sbatch --parsable {array})\n\
         # --parsable prints JOBID or JOBID;CLUSTER\n\
         jobid=${{jobid%%;*}}\n\
         sbatch --dependency=afterany:\"$jobid\" {collect}\n",
        array = q(&job.out.join("sweep.sbatch")),
        collect = q(&job.out.join("collect.sbatch")),
    );
    (array, collect, submit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_survives_single_quotes_and_spaces() {
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
        assert_eq!(sh_word("--service-timeout"), "--service-timeout");
        assert_eq!(sh_word("http://h:8720/x"), "http://h:8720/x");
        assert_eq!(sh_word("a b"), "'a b'");
        assert_eq!(sh_word(""), "''");
    }
}
