//! The .rplw file: round trip, and every kind of damage rejected with a typed error.
use rpl_core::observation::{Layout, PAPER_DIM};
use rpl_core::policy::{layout, PolicyWeights, H1};
use rpl_core::rplw::{self, LayerSizes, Metadata, RplwError};
use rpl_core::Params;

const META: Metadata<'static> = Metadata {
    seed: 17,
    iteration: 1200,
    sigma: 0.05,
    datasets: "hotel,zara01,zara02",
    note: "test",
};

/// A motion-layout file (it stores every weight).
fn encoded(weights: &PolicyWeights) -> Vec<u8> {
    encoded_as(weights, Layout::Motion)
}

fn encoded_as(weights: &PolicyWeights, layout: Layout) -> Vec<u8> {
    let mut out = vec![0u8; rplw::encoded_len(layout, &Params::PAPER, &META)];
    let n = rplw::encode(weights, layout, &Params::PAPER, &META, &mut out).expect("encode");
    assert_eq!(n, out.len());
    out
}

/// Whether flat index `i` is one of the paper layout's unused motion inputs.
fn motion_only(i: usize) -> bool {
    let rel = |r: std::ops::Range<usize>| r.contains(&i).then(|| i - r.start);
    rel(layout::OBS_SHIFT).is_some_and(|k| k >= PAPER_DIM)
        || rel(layout::OBS_SCALE).is_some_and(|k| k >= PAPER_DIM)
        || rel(layout::W1).is_some_and(|k| k >= PAPER_DIM * H1)
}

#[test]
fn a_paper_layout_file_holds_the_21_input_network_and_decodes_with_zero_motion_rows() {
    let w = Box::new(PolicyWeights::pseudorandom(4, 1.0));
    let file = encoded_as(&w, Layout::Paper);
    assert_eq!(file.len(), encoded(&w).len() - 4 * (2 * 6 + 6 * H1));
    let mut back = Box::new(PolicyWeights::pseudorandom(9, 1.0));
    let info = rplw::decode(&file, &mut back).expect("decode");
    assert_eq!(info.layout, Layout::Paper);
    for i in 0..rpl_core::N_PARAMS {
        let expected = if motion_only(i) { 0.0 } else { w.flat[i] };
        assert_eq!(back.flat[i].to_bits(), expected.to_bits(), "parameter {i}");
    }
    // Byte 5 is the input width (the layout's), and the byte after the five sizes is the layout (0: paper).
    assert_eq!(&file[5..8], &[21, 0x80, 0x02]);
}

#[test]
fn version_1_files_are_the_paper_layout() {
    // Version 1 was version 2's paper layout without the layout byte (after the sizes: 21, 256, 64, 64, 2).
    let w = Box::new(PolicyWeights::pseudorandom(12, 1.0));
    let v2 = encoded_as(&w, Layout::Paper);
    let sizes_end = 5 + 1 + 2 + 1 + 1 + 1;
    assert_eq!(v2[sizes_end], 0, "the layout byte");
    let mut v1 = v2[..sizes_end].to_vec();
    v1[4] = 1;
    v1.extend_from_slice(&v2[sizes_end + 1..v2.len() - 4]);
    let v1 = reseal(v1);
    let mut back = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(&v1, &mut back).expect("decode");
    assert_eq!((info.layout, info.meta), (Layout::Paper, META));
    let mut from_v2 = Box::new(PolicyWeights::zeroed());
    rplw::decode(&v2, &mut from_v2).expect("decode");
    assert!(*back == *from_v2);
}

fn header_len(file: &[u8]) -> usize {
    // Everything before the weights' bytes: the file minus the weights and the checksum.
    file.len() - 4 * rpl_core::N_PARAMS - 4
}

#[test]
fn round_trip_is_exact() {
    let w = Box::new(PolicyWeights::pseudorandom(3, 1.0));
    let file = encoded(&w);
    assert_eq!(&file[..4], b"RPLW");
    let mut back = Box::new(PolicyWeights::zeroed());
    let info = rplw::decode(&file, &mut back).expect("decode");
    assert_eq!(info.layout, Layout::Motion);
    assert!(w
        .flat
        .iter()
        .zip(back.flat.iter())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(info.params, Params::PAPER);
    assert_eq!(info.meta, META);
    assert_eq!(info.checksum, rplw::crc32(&file[..file.len() - 4]));
    // The same input gives the same bytes.
    assert_eq!(encoded(&w), file);
}

#[test]
fn special_values_survive_and_non_finite_ones_are_refused() {
    let mut w = Box::new(PolicyWeights::zeroed());
    w.flat[0] = -0.0;
    w.flat[1] = f32::MIN_POSITIVE / 2.0;
    let file = encoded(&w);
    let mut back = Box::new(PolicyWeights::zeroed());
    rplw::decode(&file, &mut back).expect("decode");
    for i in 0..2 {
        assert_eq!(w.flat[i].to_bits(), back.flat[i].to_bits());
    }
    // A NaN or an infinity is refused both ways: the writer's error, and a reader's of a file resealed by hand
    // (found by the `rplw` fuzz target, which passes checksums).
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut v = w.clone();
        v.flat[2] = bad;
        let mut out = vec![0u8; file.len()];
        assert_eq!(
            rplw::encode(&v, Layout::Motion, &Params::PAPER, &META, &mut out),
            Err(RplwError::NotFinite)
        );
        // The motion layout stores every weight in order: weight 2 is the third f32 after the header.
        let at = header_len(&file) + 4 * 2;
        let mut body = file[..file.len() - 4].to_vec();
        body[at..at + 4].copy_from_slice(&bad.to_le_bytes());
        let mut untouched = Box::new(PolicyWeights::zeroed());
        assert_eq!(
            rplw::decode(&reseal(body), &mut untouched).err(),
            Some(RplwError::NotFinite)
        );
        assert!(*untouched == PolicyWeights::zeroed(), "left unchanged on error");
    }
}

fn assert_rejected(bytes: &[u8], what: &str) {
    let mut sink = Box::new(PolicyWeights::zeroed());
    sink.flat[rpl_core::N_PARAMS / 2] = 42.0;
    let before = sink.clone();
    match rplw::decode(bytes, &mut sink) {
        Ok(_) => panic!("{what}: accepted"),
        Err(e) => assert!(!format!("{e}").is_empty()),
    }
    assert!(*sink == *before, "{what}: weights were written despite the error");
}

#[test]
fn header_flips_of_every_bit_pattern_are_rejected_with_their_typed_error() {
    let file = encoded(&PolicyWeights::pseudorandom(5, 1.0));
    // Every byte of the header and the checksum with three flip patterns (the exhaustive test below flips
    // every byte of the file with one).
    let h = header_len(&file);
    for at in (0..h).chain(file.len() - 4..file.len()) {
        for flip in [0x01u8, 0x80, 0x5a] {
            let mut bad = file.clone();
            bad[at] ^= flip;
            assert_rejected(&bad, &format!("flip {flip:#x} at byte {at}"));
        }
    }
    let mut bad = file.clone();
    bad[0] ^= 1;
    assert_eq!(
        rplw::decode(&bad, &mut PolicyWeights::zeroed()),
        Err(RplwError::NotRplw)
    );
    let mut bad = file.clone();
    bad[200] ^= 1;
    assert!(matches!(
        rplw::decode(&bad, &mut PolicyWeights::zeroed()),
        Err(RplwError::ChecksumMismatch { .. })
    ));
}

#[test]
fn truncations_and_extensions_are_rejected() {
    let file = encoded(&PolicyWeights::pseudorandom(6, 1.0));
    let h = header_len(&file);
    for len in (0..h + 16)
        .chain((h..file.len()).step_by(97))
        .chain(file.len() - 8..file.len())
    {
        assert_rejected(&file[..len], &format!("truncated to {len}"));
    }
    assert!(matches!(
        rplw::decode(&file[..10], &mut PolicyWeights::zeroed()),
        Err(RplwError::Truncated { len: 10 })
    ));
    let mut longer = file.clone();
    longer.extend_from_slice(&[0, 0, 0, 0]);
    assert_rejected(&longer, "4 bytes appended");
}

#[test]
fn foreign_files_are_rejected() {
    assert_eq!(
        rplw::decode(b"", &mut PolicyWeights::zeroed()),
        Err(RplwError::Truncated { len: 0 })
    );
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x01\0\0\0\x01\x08\x06\0\0\0\x1f\x15\xc4\x89\0\0\0\rIDATx\x9cc\xf8\x0f\0\0\x01\x01\x00\x05\x18\xd8N\0\0\0\0IEND\xaeB`\x82\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0";
    assert_eq!(rplw::decode(png, &mut PolicyWeights::zeroed()), Err(RplwError::NotRplw));
}

/// Re-seals a modified body with a valid checksum, as a writer of another version or size would.
fn reseal(mut body: Vec<u8>) -> Vec<u8> {
    let crc = rplw::crc32(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    body
}

#[test]
fn other_versions_and_sizes_are_typed_errors() {
    let file = encoded(&PolicyWeights::pseudorandom(8, 1.0));
    let body = file[..file.len() - 4].to_vec();
    // Byte 4 is the version (varint 2).
    let mut v3 = body.clone();
    v3[4] = 3;
    assert_eq!(
        rplw::decode(&reseal(v3), &mut PolicyWeights::zeroed()),
        Err(RplwError::UnsupportedVersion { found: 3 })
    );
    // Bytes 5.. are the sizes as varints: 27, then 256 (two bytes 0x80 0x02).
    assert_eq!(&body[5..8], &[27, 0x80, 0x02]);
    let mut other = body.clone();
    other[5] = 21;
    // A motion file claiming 21 inputs.
    let expected = LayerSizes {
        obs: 21,
        ..LayerSizes::COMPILED
    };
    assert_eq!(
        rplw::decode(&reseal(other), &mut PolicyWeights::zeroed()),
        Err(RplwError::SizeMismatch { found: expected })
    );
    // A valid checksum over contents that do not decode.
    let mut cut = body.clone();
    cut.truncate(body.len() - 100);
    assert_eq!(
        rplw::decode(&reseal(cut), &mut PolicyWeights::zeroed()),
        Err(RplwError::Malformed)
    );
}

#[test]
fn encoding_into_a_small_buffer_is_an_error() {
    let mut out = vec![0u8; 1000];
    assert!(matches!(
        rplw::encode(
            &PolicyWeights::zeroed(),
            Layout::Motion,
            &Params::PAPER,
            &META,
            &mut out
        ),
        Err(RplwError::BufferTooSmall { .. })
    ));
}

#[test]
fn every_single_byte_flip_is_rejected() {
    // Exhaustive: every one of the file's 227,502 bytes flipped (XOR 0xff, in place and back).
    let mut file = encoded(&PolicyWeights::pseudorandom(10, 1.0));
    let mut sink = Box::new(PolicyWeights::zeroed());
    for at in 0..file.len() {
        file[at] ^= 0xff;
        assert!(rplw::decode(&file, &mut sink).is_err(), "flip at byte {at} accepted");
        file[at] ^= 0xff;
    }
    assert!(rplw::decode(&file, &mut sink).is_ok());
}

#[test]
fn every_truncation_is_rejected() {
    let file = encoded(&PolicyWeights::pseudorandom(11, 1.0));
    let mut sink = Box::new(PolicyWeights::zeroed());
    for len in 0..file.len() {
        assert!(
            rplw::decode(&file[..len], &mut sink).is_err(),
            "truncation to {len} accepted"
        );
    }
}
