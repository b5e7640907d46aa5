//! `locspace-gpu`: the command line. Parses flags, calls the library,
//! reports; all logic lives in the library. Exit codes: 0 success, 1 a
//! failure while computing, 2 bad input (scene file, flags, queries).

mod cli;

fn main() {
    std::process::exit(cli::run());
}
