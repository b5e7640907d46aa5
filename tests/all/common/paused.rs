//! A run of the binary held at known steps by its testing aid
//! (src/cli/test_pause.rs): the test acts there (a signal, a second run into
//! the folder) whatever the machine's speed, with neither sleeps nor
//! polling deadlines.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStderr, Command, ExitStatus, Stdio};

pub struct Paused {
    pub child: Child,
    err: BufReader<ChildStderr>,
    /// Its stderr so far.
    pub seen: String,
}

impl Paused {
    /// Starts `cmd` to pause at each of `events` (comma-separated).
    pub fn spawn(mut cmd: Command, events: &str) -> Paused {
        let mut child = cmd
            .env("LOCSPACE_TEST_PAUSE", events)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the binary runs");
        let err = BufReader::new(child.stderr.take().unwrap());
        Paused {
            child,
            err,
            seen: String::new(),
        }
    }

    /// Reads its stderr until it says it paused at `event`; fails, with
    /// what it said, if it ends first.
    pub fn wait_for(&mut self, event: &str) {
        let want = format!("paused: {event}");
        let mut line = String::new();
        loop {
            line.clear();
            let read = self.err.read_line(&mut line).unwrap();
            assert!(read > 0, "the run ended before {want:?}:\n{}", self.seen);
            self.seen.push_str(&line);
            if line.trim_end() == want {
                return;
            }
        }
    }

    /// Lets it go on from its pause.
    pub fn go_on(&mut self) {
        let stdin = self.child.stdin.as_mut().unwrap();
        stdin.write_all(b"\n").unwrap();
        stdin.flush().unwrap();
    }

    /// Its exit and all it said on stderr (its stdin closed: every later
    /// pause goes on at once).
    pub fn finish(mut self) -> (ExitStatus, String) {
        drop(self.child.stdin.take());
        std::io::Read::read_to_string(&mut self.err, &mut self.seen).unwrap();
        (self.child.wait().unwrap(), self.seen)
    }

    /// Sends it `signal` (`-INT`, `-TERM`, ...).
    pub fn signal(&self, signal: &str) {
        let ok = Command::new("kill")
            .args([signal, &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
    }
}
