//! `rpl-tools decode`: a raw byte capture of one device as JSON lines, one object per message; a damaged
//! message is an `{"error": ...}` object and decoding goes on.

use rpl_runtime::codec::Decoder;
use rpl_runtime::hokuyo::{ReplyBody, ReplyParser};
use rpl_runtime::kobuki::{Command, Feedback, FrameFinder, SubPayload};
use rpl_runtime::uwb::{self, ListenerDecoder, Position, ShellLine};
use serde_json::{json, Value};

/// Hokuyo SCIP 2.0 replies.
pub fn hokuyo(bytes: &[u8]) -> Vec<Value> {
    let mut p = ReplyParser::new();
    p.push(bytes);
    std::iter::from_fn(|| p.next())
        .map(|r| match r {
            Err(e) => json!({ "error": e.to_string() }),
            Ok(r) => {
                let mut v = json!({ "command": r.echo.as_str(), "status": r.status.as_str(), "ok": r.is_ok() });
                match r.body {
                    ReplyBody::Empty => {}
                    ReplyBody::Scan { timestamp_ms, values } => {
                        v["timestamp_ms"] = json!(timestamp_ms);
                        v["ranges_mm"] = json!(values.as_slice());
                    }
                    ReplyBody::Params(p) => {
                        v["params"] = Value::Object(
                            p.iter()
                                .map(|(k, x)| (k.as_str().to_owned(), Value::String(x.as_str().to_owned())))
                                .collect(),
                        );
                    }
                }
                v
            }
        })
        .collect()
}

fn sub_payload(s: &SubPayload) -> Value {
    match s {
        SubPayload::BasicSensorData(b) => {
            json!({ "id": 1, "name": "basic_sensor_data", "timestamp": b.timestamp, "bumper": b.bumper,
            "wheel_drop": b.wheel_drop, "cliff": b.cliff, "left_encoder": b.left_encoder, "right_encoder": b.right_encoder,
            "left_pwm": b.left_pwm, "right_pwm": b.right_pwm, "buttons": b.buttons, "charger": b.charger, "battery": b.battery,
            "over_current": b.over_current })
        }
        SubPayload::DockingIr { right, central, left } => {
            json!({ "id": 3, "name": "docking_ir", "right": right, "central": central, "left": left })
        }
        SubPayload::Inertial { angle, angle_rate } => {
            json!({ "id": 4, "name": "inertial_sensor", "angle": angle, "angle_rate": angle_rate })
        }
        SubPayload::Cliff { right, central, left } => {
            json!({ "id": 5, "name": "cliff", "right": right, "central": central, "left": left })
        }
        SubPayload::Current { left, right } => json!({ "id": 6, "name": "current", "left": left, "right": right }),
        SubPayload::HardwareVersion(v) => {
            json!({ "id": 10, "name": "hardware_version", "major": v.major, "minor": v.minor, "patch": v.patch })
        }
        SubPayload::FirmwareVersion(v) => {
            json!({ "id": 11, "name": "firmware_version", "major": v.major, "minor": v.minor, "patch": v.patch })
        }
        SubPayload::Gyro(g) => json!({ "id": 13, "name": "three_axis_gyro", "frame_id": g.frame_id,
            "samples": g.samples[..g.count as usize].iter().map(|s| json!({ "x": s[0], "y": s[1], "z": s[2] })).collect::<Vec<_>>() }),
        SubPayload::GeneralPurposeInput { digital, analog } => {
            json!({ "id": 16, "name": "general_purpose_input", "digital_input": digital, "analog_input": analog })
        }
        SubPayload::UniqueDeviceId(u) => {
            json!({ "id": 19, "name": "unique_device_identifier", "udid0": u[0], "udid1": u[1], "udid2": u[2] })
        }
        SubPayload::ControllerInfo { kind, p, i, d } => {
            json!({ "id": 21, "name": "controller_info", "type": kind, "p_gain": p, "i_gain": i, "d_gain": d })
        }
        SubPayload::Unknown { id, len } => json!({ "id": id, "name": "unknown", "length": len }),
    }
}

fn command(c: &Command) -> Value {
    match *c {
        Command::BaseControl { speed, radius } => {
            json!({ "command": "base_control", "speed": speed, "radius": radius })
        }
        Command::Sound { note, duration_ms } => json!({ "command": "sound", "note": note, "duration": duration_ms }),
        Command::SoundSequence(s) => json!({ "command": "sound_sequence", "sequence": s }),
        Command::RequestExtra(f) => json!({ "command": "request_extra", "flags": f }),
        Command::GeneralPurposeOutput(w) => json!({ "command": "general_purpose_output", "value": w }),
        Command::SetControllerGain { kind, p, i, d } => {
            json!({ "command": "set_controller_gain", "type": kind, "p_gain": p, "i_gain": i, "d_gain": d })
        }
        Command::GetControllerGain => json!({ "command": "get_controller_gain" }),
    }
}

/// Kobuki packets: feedback sub-payloads (a capture of what the base sends), or with `commands` the packets
/// the host sends (their sub-payload ids overlap with the feedback's, so the direction must be given).
pub fn kobuki(bytes: &[u8], commands: bool) -> Vec<Value> {
    let mut f = FrameFinder::new();
    f.push(bytes);
    std::iter::from_fn(|| f.next())
        .map(|e| match e {
            Err(e) => json!({ "error": e.to_string() }),
            Ok(payload) if commands => match Command::parse(&payload) {
                Ok(c) => {
                    let mut v = command(&c);
                    v["kind"] = json!("command");
                    v
                }
                Err(e) => json!({ "error": e.to_string() }),
            },
            Ok(payload) => match Feedback::parse(&payload) {
                Ok(fb) => {
                    json!({ "kind": "feedback", "sub_payloads": fb.items.iter().map(sub_payload).collect::<Vec<_>>() })
                }
                Err(e) => json!({ "error": e.to_string() }),
            },
        })
        .collect()
}

fn position(p: &Position) -> Value {
    json!({ "x_mm": p.x_mm, "y_mm": p.y_mm, "z_mm": p.z_mm, "quality": p.quality })
}

/// DWM1001 output: TLV responses (when the capture starts with `40 01`) or shell lines.
pub fn dwm(bytes: &[u8]) -> Vec<Value> {
    if bytes.starts_with(&[0x40, 0x01]) {
        return split_tlv_responses(bytes)
            .into_iter()
            .map(|r| match uwb::parse_loc_get(r) {
                Err(e) => json!({ "error": e.to_string() }),
                Ok((pos, ranges)) => json!({
                    "kind": "tlv", "position": pos.as_ref().map(position),
                    "ranges": ranges.iter().map(|a| json!({ "id": format!("{:x}", a.id), "distance_mm": a.distance_mm, "quality": a.quality,
                        "anchor": a.anchor.as_ref().map(position) })).collect::<Vec<_>>(),
                }),
            })
            .collect();
    }
    let mut out = Vec::new();
    let mut s = ListenerDecoder::new();
    s.push(bytes);
    while let Some(line) = s.next() {
        out.push(match line {
            Err(e) => json!({ "error": e.to_string() }),
            Ok(ShellLine::Own(p)) => json!({ "kind": "position", "position": position(&p) }),
            Ok(ShellLine::Tag { index, id, position: p }) => {
                json!({ "kind": "tag", "index": index, "id": id.as_str(), "position": position(&p) })
            }
            Ok(ShellLine::Ranges { ranges, position: p }) => {
                json!({ "kind": "ranges", "position": p.as_ref().map(position),
                "ranges": ranges.iter().map(|a| json!({ "id": format!("{:04x}", a.id), "distance_mm": a.distance_mm,
                    "anchor": a.anchor.as_ref().map(position) })).collect::<Vec<_>>() })
            }
            Ok(ShellLine::Other(t)) => json!({ "kind": "other", "text": t.as_str() }),
        });
    }
    out
}

/// Cuts concatenated TLV responses at each return-value TLV (`40 01 xx`).
fn split_tlv_responses(bytes: &[u8]) -> Vec<&[u8]> {
    let mut starts = Vec::new();
    let mut at = 0usize;
    while at + 1 < bytes.len() {
        if bytes[at] == 0x40 && bytes[at + 1] == 0x01 {
            starts.push(at);
        }
        at += 2 + bytes[at + 1] as usize;
    }
    let mut out = Vec::new();
    for (k, &s) in starts.iter().enumerate() {
        let end = starts.get(k + 1).copied().unwrap_or(bytes.len());
        out.push(&bytes[s..end.min(bytes.len())]);
    }
    if starts.is_empty() {
        out.push(bytes);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn captures_decode() {
        let k = kobuki(
            include_bytes!("../../robot-runtime/tests/fixtures/kobuki_feedback_81B.bin"),
            false,
        );
        assert_eq!(k.len(), 1);
        assert_eq!(k[0]["sub_payloads"][0]["left_encoder"], 65532);
        let cmd = kobuki(&[0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04], true);
        assert_eq!(cmd[0]["command"], "base_control");
        assert_eq!(cmd[0]["radius"], -100);
        let h = hokuyo(include_bytes!(
            "../../robot-runtime/tests/fixtures/hokuyo_gd_scan_2134B.bin"
        ));
        assert_eq!(h[0]["ranges_mm"].as_array().unwrap().len(), 682);
        assert_eq!(h[0]["timestamp_ms"], 11_149_560);
        let u = dwm(b"POS,0,0A3C,1.23,4.56,0.00,90,1\nPOS,1,0B11,2.00,1.00,0.00,95,1\ngarbage,x\n");
        assert_eq!(u.len(), 3);
        assert_eq!(u[1]["position"]["x_mm"], 2000);
        let tlv = dwm(&[
            0x40, 0x01, 0x00, 0x41, 0x0D, 0x79, 0, 0, 0, 0x32, 0, 0, 0, 0xFB, 0, 0, 0, 0x64, 0x40, 0x01, 0x00, 0x41,
            0x0D, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, 50,
        ]);
        assert_eq!(tlv.len(), 2);
        assert_eq!(tlv[1]["position"]["z_mm"], 3);
        // Damage is an error object and decoding goes on.
        let mut bytes = vec![0xAA, 0x55, 0x05, 0x03, 0x03, 0x01, 0x00, 0x00, 0x05];
        bytes.extend_from_slice(&[0xAA, 0x55, 0x05, 0x03, 0x03, 0x01, 0x00, 0x00, 0x04]);
        let k = kobuki(&bytes, false);
        assert!(k.iter().any(|v| v.get("error").is_some()) && k.iter().any(|v| v["kind"] == "feedback"));
    }
}
