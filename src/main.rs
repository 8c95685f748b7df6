//! The `perimo` command line. The controller daemon and the `wipe` scenario
//! arrive with the controller; for now this prints the version and help.

use clap::Parser;

/// perimo: learn a periodic motion from a person, keep a tool in contact with a
/// surface through force feedback, and be coached by pushes and gestures.
#[derive(Parser, Debug)]
#[command(name = "perimo", version, about, long_about = None)]
struct Cli {}

fn main() {
    let _cli = Cli::parse();
    println!("perimo {}", env!("CARGO_PKG_VERSION"));
}
