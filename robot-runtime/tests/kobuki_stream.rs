//! The Kobuki frame finder on random and mutated streams: no panic, bounded memory, and every intact frame
//! after the damage is found again.
use proptest::prelude::*;
use rpl_runtime::codec::Decoder;
use rpl_runtime::kobuki::{Feedback, FrameFinder};

const CAPTURE: &[u8] = include_bytes!("fixtures/kobuki_feedback_81B.bin");

fn drain(f: &mut FrameFinder) -> Vec<Vec<u8>> {
    let mut frames = Vec::new();
    while let Some(e) = f.next() {
        assert!(f.pending() <= FrameFinder::CAPACITY);
        if let Ok(p) = e {
            // Whatever the finder accepts, the feedback decoder takes without panicking.
            let _ = Feedback::parse(&p);
            frames.push(p.to_vec());
        }
    }
    frames
}

proptest! {
    #[test]
    fn random_bytes_never_panic_and_stay_bounded(chunks in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..300), 0..20)) {
        let mut f = FrameFinder::new();
        for c in &chunks {
            f.push(c);
            drain(&mut f);
            prop_assert!(f.pending() <= FrameFinder::CAPACITY);
        }
    }

    #[test]
    fn a_good_frame_after_garbage_is_found(garbage in prop::collection::vec(any::<u8>(), 0..400), split in 0usize..81) {
        let mut f = FrameFinder::new();
        f.push(&garbage);
        let mut frames = drain(&mut f);
        f.push(&CAPTURE[..split]);
        frames.extend(drain(&mut f));
        f.push(&CAPTURE[split..]);
        frames.extend(drain(&mut f));
        // A bogus header in the garbage may claim up to 255 bytes and swallow the first copy; the stream
        // goes on (here: four more copies, 324 bytes), and the finder is back in step within one maximal
        // frame (259 bytes), even after a false frame that passed both checks.
        for _ in 0..4 {
            f.push(CAPTURE);
            frames.extend(drain(&mut f));
        }
        prop_assert!(frames.iter().any(|p| p.as_slice() == &CAPTURE[3..80]), "capture not found after {} garbage bytes", garbage.len());
    }

    #[test]
    fn mutated_captures_never_panic(flips in prop::collection::vec((0usize..81, any::<u8>()), 1..6), cut in 0usize..81) {
        let mut bytes = CAPTURE.to_vec();
        for (at, x) in flips {
            bytes[at] ^= x;
        }
        bytes.truncate(cut.max(1));
        for _ in 0..4 {
            bytes.extend_from_slice(CAPTURE);
        }
        let mut f = FrameFinder::new();
        f.push(&bytes);
        let frames = drain(&mut f);
        // The intact copies that follow are found (the first may be swallowed by a damaged header).
        prop_assert!(frames.iter().any(|p| p.as_slice() == &CAPTURE[3..80]));
    }
}
