//! `ringpack bag repair DIR`: makes a recording whose writer was killed readable again (as
//! `ros2 bag reindex` does for rosbag2): the MCAP file is rewritten from its complete records
//! with a summary section, and `metadata.yaml` is rebuilt from its messages
//! ([`crate::io::bag::repair`]).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::CliError;

/// `ringpack bag`.
#[derive(Debug, Args)]
pub struct BagArgs {
    /// What to do with the bag.
    #[command(subcommand)]
    pub command: BagCommand,
}

/// The `bag` subcommands.
#[derive(Debug, Subcommand)]
pub enum BagCommand {
    /// Rewrite a recording whose writer was killed (no MCAP summary, or no metadata.yaml)
    /// from its complete records, and rebuild its metadata.yaml. A complete recording is
    /// left as it is (only metadata.yaml is rewritten).
    Repair {
        /// The bag directory.
        dir: PathBuf,
    },
}

/// Runs `ringpack bag ...`.
pub fn run(args: &BagArgs) -> Result<(), CliError> {
    match &args.command {
        BagCommand::Repair { dir } => {
            let r = crate::io::bag::repair(dir)?;
            if r.was_complete {
                println!(
                    "{}: complete, {} messages; metadata.yaml rewritten",
                    r.file.display(),
                    r.messages
                );
            } else {
                println!(
                    "{}: repaired, {} messages kept, {} trailing bytes of an unfinished record \
                     dropped; metadata.yaml rewritten",
                    r.file.display(),
                    r.messages,
                    r.dropped_bytes
                );
            }
            Ok(())
        }
    }
}
