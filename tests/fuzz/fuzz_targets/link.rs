//! rpl_core::link frames between the robot's laptop and a Cortex-M controller, both directions, a byte at a
//! time: every message found encodes to a frame that decodes to itself.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_core::link::{Decoder, MAX_FRAME};

fuzz_target!(|data: &[u8]| {
    for to_device in [false, true] {
        let mut decoder = Decoder::new(to_device);
        for &byte in data {
            decoder.push(byte);
            while let Some(frame) = decoder.next_frame() {
                let Ok(message) = frame else { continue };
                let mut buf = [0u8; MAX_FRAME];
                let n = message.encode(&mut buf);
                let mut again = Decoder::new(to_device);
                buf[..n].iter().for_each(|&b| again.push(b));
                assert_eq!(again.next_frame(), Some(Ok(message)));
            }
        }
    }
});
