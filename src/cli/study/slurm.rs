//! `--emit slurm SLURMDIR`: a Slurm job array that runs a plan's cases, one array task per
//! chunk of `--chunk` cases, each task `ringpack study --plan PLAN --out DIR --case-index
//! $SLURM_ARRAY_TASK_ID --chunk K`, and a collect job that builds the table once the array
//! is over.
//!
//! Written into `SLURMDIR`: `study.sbatch` (the array), `collect.sbatch` (`ringpack study
//! --collect DIR`) and `submit.sh` (submits the array, then the collect job with
//! `--dependency=afterany:<array job>`). Every path in them is absolute; tasks run in the
//! directory `--emit` was run from (`--chdir`), where the plan's relative file names were
//! resolved.

use std::path::{Path, PathBuf};

use crate::cli::CliError;

/// What the scripts need.
#[derive(Debug, Clone)]
pub struct SlurmJob {
    /// The `ringpack` executable.
    pub exe: PathBuf,
    /// The plan file.
    pub plan: PathBuf,
    /// The study directory.
    pub out: PathBuf,
    /// The working directory of the tasks.
    pub workdir: PathBuf,
    /// Cases in the plan.
    pub cases: usize,
    /// Cases per array task.
    pub chunk: usize,
    /// Extra `#SBATCH` options (e.g. `--partition=short`), one per line.
    pub options: Vec<String>,
}

/// Quotes `s` for a POSIX shell (single quotes).
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

fn q(p: &Path) -> String {
    shell_quote(&p.display().to_string())
}

impl SlurmJob {
    /// Array tasks: `ceil(cases / chunk)`.
    pub fn tasks(&self) -> usize {
        self.cases.div_ceil(self.chunk.max(1))
    }

    /// The array script.
    pub fn array_script(&self, logs: &Path) -> String {
        let mut s = String::from("#!/bin/bash\n");
        s.push_str("#SBATCH --job-name=ringpack-study\n");
        s.push_str(&format!(
            "#SBATCH --array=0-{}\n",
            self.tasks().saturating_sub(1)
        ));
        s.push_str("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n");
        s.push_str(&format!("#SBATCH --chdir={}\n", q(&self.workdir)));
        s.push_str(&format!(
            "#SBATCH --output={}\n",
            q(&logs.join("case_%A_%a.out"))
        ));
        for o in &self.options {
            s.push_str(&format!("#SBATCH {o}\n"));
        }
        s.push_str(&format!(
            "# {} case(s), {} per task; the table: ringpack study --collect {}\n",
            self.cases,
            self.chunk,
            q(&self.out)
        ));
        s.push_str("set -eu\n");
        s.push_str(&format!(
            "exec {} study --plan {} --out {} --case-index \"$SLURM_ARRAY_TASK_ID\" --chunk {}\n",
            q(&self.exe),
            q(&self.plan),
            q(&self.out),
            self.chunk
        ));
        s
    }

    /// The collect script.
    pub fn collect_script(&self, logs: &Path) -> String {
        let mut s = String::from("#!/bin/bash\n");
        s.push_str("#SBATCH --job-name=ringpack-collect\n");
        s.push_str("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n");
        s.push_str(&format!("#SBATCH --chdir={}\n", q(&self.workdir)));
        s.push_str(&format!(
            "#SBATCH --output={}\n",
            q(&logs.join("collect_%j.out"))
        ));
        for o in &self.options {
            s.push_str(&format!("#SBATCH {o}\n"));
        }
        s.push_str("set -eu\n");
        s.push_str(&format!(
            "exec {} study --collect {}\n",
            q(&self.exe),
            q(&self.out)
        ));
        s
    }

    /// Writes the three scripts into `dir`; their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, CliError> {
        let logs = dir.join("logs");
        std::fs::create_dir_all(&logs).map_err(|source| CliError::OutputDir {
            path: logs.clone(),
            source,
        })?;
        let array = dir.join("study.sbatch");
        let collect = dir.join("collect.sbatch");
        let submit = dir.join("submit.sh");
        let submit_text = format!(
            "#!/bin/sh\n# submits the case array, then the table once every task has ended\n\
             set -eu\njob=$(sbatch --parsable {})\njob=${{job%%;*}}\n\
             sbatch --parsable --dependency=afterany:\"$job\" {}\necho \"$job\"\n",
            q(&array),
            q(&collect)
        );
        for (p, text) in [
            (&array, self.array_script(&logs)),
            (&collect, self.collect_script(&logs)),
            (&submit, submit_text),
        ] {
            std::fs::write(p, text)
                .map_err(|e| CliError::Plot(format!("{}: cannot write: {e}", p.display())))?;
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755));
            }
        }
        Ok(vec![array, collect, submit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_covers_every_chunk_and_quotes_paths() {
        let job = SlurmJob {
            exe: "/usr/bin/ringpack".into(),
            plan: "/p/my plan.yaml".into(),
            out: "/o".into(),
            workdir: "/w".into(),
            cases: 10,
            chunk: 4,
            options: vec!["--partition=short".into()],
        };
        assert_eq!(job.tasks(), 3);
        let s = job.array_script(Path::new("/s/logs"));
        assert!(s.contains("#SBATCH --array=0-2\n"), "{s}");
        assert!(s.contains("#SBATCH --partition=short\n"), "{s}");
        assert!(
            s.contains(
                "exec /usr/bin/ringpack study --plan '/p/my plan.yaml' --out /o \
                 --case-index \"$SLURM_ARRAY_TASK_ID\" --chunk 4\n"
            ),
            "{s}"
        );
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
    }
}
