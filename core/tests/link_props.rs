//! The firmware protocol's decoder on arbitrary bytes: never a panic, bounded, and a frame after any garbage
//! is found.
use proptest::prelude::*;
use rpl_core::link::{Decoder, Message, MAX_FRAME};
use rpl_core::Observation;

fn decode_all(d: &mut Decoder, bytes: &[u8]) -> Vec<Message> {
    let mut out = Vec::new();
    for &b in bytes {
        d.push(b);
        while let Some(r) = d.next_frame() {
            if let Ok(m) = r {
                out.push(m);
            }
        }
    }
    out
}

proptest! {
    #[test]
    fn any_bytes_are_safe(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let mut d = Decoder::new(true);
        decode_all(&mut d, &bytes);
    }

    #[test]
    fn a_frame_after_garbage_and_a_flush_is_found(
        garbage in proptest::collection::vec(any::<u8>(), 0..600),
        values in proptest::collection::vec(-10.0f32..10.0, rpl_core::OBS_DIM),
    ) {
        let obs = Observation(core::array::from_fn(|k| values[k]));
        let mut frame = [0u8; MAX_FRAME];
        let n = Message::Observation(obs).encode(&mut frame);
        // Garbage may announce a long frame; enough zeros end any such wait (a zero length byte frame fails
        // its CRC or is a short valid frame, both leave the decoder aligned again).
        let mut stream = garbage.clone();
        stream.extend_from_slice(&[0u8; MAX_FRAME]);
        stream.extend_from_slice(&frame[..n]);
        let mut d = Decoder::new(true);
        let got = decode_all(&mut d, &stream);
        prop_assert_eq!(got.last(), Some(&Message::Observation(obs)));
    }
}
