//! The DWM1001 parsers on random input: no panic, bounded lines.
use proptest::prelude::*;
use rpl_runtime::codec::Decoder;
use rpl_runtime::uwb::{parse_line, parse_loc_get, parse_pos_get, ListenerDecoder, ShellLine, UwbError};

proptest! {
    #[test]
    fn random_frames_and_lines_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300), text in ".{0,200}") {
        let _ = parse_pos_get(&bytes);
        let _ = parse_loc_get(&bytes);
        let _ = parse_line(&text);
        let mut framed = vec![0x40, 0x01, 0x00];
        framed.extend_from_slice(&bytes);
        let _ = parse_loc_get(&framed);
        let mut s = ListenerDecoder::new();
        s.push(&bytes);
        while let Some(line) = s.next() {
            // The bound is on the bytes held: lossy UTF-8 turns each invalid byte into one character.
            let text = match line {
                Ok(ShellLine::Other(text)) => text,
                Err(UwbError::Line { line, .. }) => line,
                _ => continue,
            };
            assert!(text.chars().count() <= ListenerDecoder::MAX_LINE);
        }
    }

    #[test]
    fn csv_lines_with_random_numbers_parse_or_fail_cleanly(x in -100.0f64..100.0, y in -100.0f64..100.0, q in 0u8..=100) {
        let line = format!("POS,{x:.2},{y:.2},1.00,{q}");
        let parsed = parse_line(&line);
        prop_assert!(parsed.is_ok(), "{line}");
    }
}
