//! A command payload, as the emulated base reads it (rpl_runtime::kobuki::Command::parse): a command that parses
//! is emitted and parsed back to itself.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_runtime::codec::Decoder;
use rpl_runtime::kobuki::{Command, FrameFinder};

fuzz_target!(|data: &[u8]| {
    if let Ok(command) = Command::parse(data) {
        let framed = command.to_bytes();
        let mut frames = FrameFinder::new();
        frames.push(&framed);
        let payload = frames.next().expect("one frame").expect("an intact frame");
        assert_eq!(Command::parse(&payload), Ok(command));
    }
});
