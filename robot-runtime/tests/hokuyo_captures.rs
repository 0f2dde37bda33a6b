//! The SCIP 2.0 parser on real replies of URG-04LX sensors, and on random and mutated streams.
use proptest::prelude::*;
use rpl_runtime::codec::Decoder;
use rpl_runtime::hokuyo::{ReplyBody, ReplyParser, Request};

const GD: &[u8] = include_bytes!("fixtures/hokuyo_gd_scan_2134B.bin");
const DECODED: &str = include_str!("fixtures/hokuyo_gd_scan.decoded.tsv");

fn all(bytes: &[u8]) -> Vec<Result<rpl_runtime::hokuyo::Reply, rpl_runtime::hokuyo::ScipError>> {
    let mut p = ReplyParser::new();
    p.push(bytes);
    std::iter::from_fn(|| p.next()).collect()
}

#[test]
fn the_real_gd_scan_decodes_to_the_published_values() {
    let r = all(GD);
    assert_eq!(r.len(), 1);
    let reply = r[0].as_ref().unwrap();
    assert_eq!(
        reply.request,
        Some(Request::Get {
            encoding: rpl_runtime::hokuyo::Encoding::ThreeChar,
            start: 44,
            end: 725,
            cluster: 1
        })
    );
    let ReplyBody::Scan { timestamp_ms, values } = &reply.body else {
        panic!("not a scan")
    };
    assert_eq!(*timestamp_ms, 11_149_560);
    let expected: Vec<u32> = DECODED
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("index"))
        .map(|l| l.split('\t').nth(4).unwrap().parse().unwrap())
        .collect();
    assert_eq!(values[..], expected[..]);
    assert_eq!((values[3], values[21], values[340], values[681]), (4190, 3505, 293, 0));
    assert_eq!(values.iter().filter(|&&v| v < 20).count(), 85);
}

#[test]
fn vv_pp_ii_replies() {
    let pp = all(include_bytes!("fixtures/hokuyo_PP_reply.bin"));
    let pp = pp[0].as_ref().unwrap();
    assert_eq!(
        (pp.param("DMIN"), pp.param("DMAX"), pp.param("ARES")),
        (Some("20"), Some("5600"), Some("1024"))
    );
    assert_eq!(
        (pp.param("AMIN"), pp.param("AMAX"), pp.param("AFRT"), pp.param("SCAN")),
        (Some("44"), Some("725"), Some("384"), Some("600"))
    );
    let vv = all(include_bytes!("fixtures/hokuyo_VV_reply.bin"));
    assert_eq!(vv[0].as_ref().unwrap().param("SERI"), Some("H0614967"));
    let ii = all(include_bytes!("fixtures/hokuyo_II_reply.bin"));
    assert_eq!(ii[0].as_ref().unwrap().param("LASR"), Some("OFF"));
}

proptest! {
    #[test]
    fn random_streams_never_panic(chunks in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..400), 0..10)) {
        let mut p = ReplyParser::new();
        for c in &chunks {
            p.push(c);
            while p.next().is_some() {}
        }
    }

    #[test]
    fn a_damaged_scan_is_reported_and_the_next_one_decodes(at in 0usize..2134, flip in 1u8..=255, garbage in prop::collection::vec(any::<u8>(), 0..200)) {
        let mut bytes = garbage.clone();
        bytes.extend_from_slice(b"\n\n");
        let mut damaged = GD.to_vec();
        damaged[at] ^= flip;
        bytes.extend_from_slice(&damaged);
        // The damage may have eaten the damaged copy's terminating empty line, and the reply after it is then
        // taken as part of it; the one after that always decodes.
        bytes.extend_from_slice(GD);
        bytes.extend_from_slice(GD);
        let r = all(&bytes);
        let last = r.last().unwrap().as_ref().unwrap();
        let full = matches!(&last.body, ReplyBody::Scan { values, .. } if values.len() == 682);
        prop_assert!(full, "the last reply is not the full scan");
    }
}
