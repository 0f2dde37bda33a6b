//! The devices' side of the protocols: the bytes a URG-04LX, a Kobuki and a DWM1001 listener send, built
//! from values. Used by the tests and by the device emulators.

use crate::hokuyo::{self, Request};
use crate::kobuki::checksum;

/// An MD scan reply of the URG-04LX for `request` (its echo), with the 24-bit `timestamp_ms` and one raw
/// value per step (3-character encoding for MD/GD, 2 for MS/GS).
pub fn hokuyo_scan(request: &Request, timestamp_ms: u32, values_mm: &[u32]) -> Vec<u8> {
    let width = request.scan_shape().map_or(3, |(e, _)| e.width());
    let status: &[u8] = if matches!(request, Request::Measure { .. }) {
        b"99b"
    } else {
        b"00P"
    };
    let mut out = request.command().into_bytes();
    out.push(b'\n');
    out.extend_from_slice(status);
    out.push(b'\n');
    let ts = hokuyo::encode(timestamp_ms & 0xFF_FFFF, 4);
    out.extend_from_slice(&ts);
    out.push(hokuyo::checksum(&ts));
    out.push(b'\n');
    let data: Vec<u8> = values_mm.iter().flat_map(|&v| hokuyo::encode(v, width)).collect();
    for chunk in data.chunks(64) {
        out.extend_from_slice(chunk);
        out.push(hokuyo::checksum(chunk));
        out.push(b'\n');
    }
    out.push(b'\n');
    out
}

/// A reply with only a status (`00P`, `0Ee`, ...) to a request line.
pub fn hokuyo_status(request_line: &[u8], status: &[u8; 2]) -> Vec<u8> {
    let mut out = request_line.to_vec();
    out.push(b'\n');
    out.extend_from_slice(status);
    out.push(hokuyo::checksum(status));
    out.extend_from_slice(b"\n\n");
    out
}

/// A Kobuki feedback packet with Basic Sensor Data and (when given) the inertial heading in 0.01°.
pub fn kobuki_feedback(timestamp_ms: u16, left: u16, right: u16, bumper: u8, heading: Option<i16>) -> Vec<u8> {
    let mut payload = vec![0x01, 15];
    payload.extend_from_slice(&timestamp_ms.to_le_bytes());
    payload.extend_from_slice(&[bumper, 0, 0]);
    payload.extend_from_slice(&left.to_le_bytes());
    payload.extend_from_slice(&right.to_le_bytes());
    payload.extend_from_slice(&[0, 0, 0, 0, 157, 0]);
    if let Some(h) = heading {
        payload.extend_from_slice(&[0x04, 7]);
        payload.extend_from_slice(&h.to_le_bytes());
        payload.extend_from_slice(&[0, 0, 0, 0, 0]);
    }
    let mut out = vec![0xAA, 0x55, payload.len() as u8];
    out.extend_from_slice(&payload);
    out.push(checksum(&out[2..]));
    out
}

/// A DWM1001 passive listener's line for one tag (metres with two decimals).
pub fn uwb_listener_line(index: u8, id: &str, x: f32, y: f32, quality: u8) -> Vec<u8> {
    format!("POS,{index},{id},{x:.2},{y:.2},0.00,{quality},1\r\n").into_bytes()
}
