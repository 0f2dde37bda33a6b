//! Feedback sub-payloads (`kobuki.md` §3), each length checked exactly; unknown ids are skipped by their
//! length, as the official driver does. The sub-payloads the runtime and the emulator both use (Basic Sensor
//! Data, Inertial) have their byte positions named ([`basic`], [`inertial`]) and a `parse` and an `emit` side
//! by side; [`FeedbackDecoder`] is the stream decoder of the base's port.

use super::frame::{emit_packet, FrameError, FrameFinder};
use crate::codec::Decoder;

/// The byte positions of Basic Sensor Data (id 1, 15 bytes).
pub mod basic {
    use core::ops::Range;
    pub const ID: u8 = 1;
    pub const LEN: u8 = 15;
    pub const TIMESTAMP: Range<usize> = 0..2;
    pub const BUMPER: usize = 2;
    pub const WHEEL_DROP: usize = 3;
    pub const CLIFF: usize = 4;
    pub const LEFT_ENCODER: Range<usize> = 5..7;
    pub const RIGHT_ENCODER: Range<usize> = 7..9;
    pub const LEFT_PWM: usize = 9;
    pub const RIGHT_PWM: usize = 10;
    pub const BUTTONS: usize = 11;
    pub const CHARGER: usize = 12;
    pub const BATTERY: usize = 13;
    pub const OVER_CURRENT: usize = 14;
}

/// The byte positions of Inertial Sensor Data (id 4, 7 bytes; the last 3 are unused).
pub mod inertial {
    use core::ops::Range;
    pub const ID: u8 = 4;
    pub const LEN: u8 = 7;
    pub const ANGLE: Range<usize> = 0..2;
    pub const ANGLE_RATE: Range<usize> = 2..4;
}

fn u16_in(d: &[u8], r: core::ops::Range<usize>) -> u16 {
    u16::from_le_bytes([d[r.start], d[r.start + 1]])
}

/// Firmware or hardware version (ids 10, 11).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Version {
    pub major: u8,
    pub minor: u8,
    pub patch: u8,
}

/// Id 1, Basic Sensor Data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct BasicSensorData {
    /// ms, wraps at 65536.
    pub timestamp: u16,
    /// 0x01 right, 0x02 centre, 0x04 left.
    pub bumper: u8,
    /// 0x01 right, 0x02 left.
    pub wheel_drop: u8,
    /// 0x01 right, 0x02 centre, 0x04 left.
    pub cliff: u8,
    /// Ticks, increasing forward, wrapping at 65536.
    pub left_encoder: u16,
    pub right_encoder: u16,
    pub left_pwm: i8,
    pub right_pwm: i8,
    pub buttons: u8,
    pub charger: u8,
    /// 0.1 V.
    pub battery: u8,
    /// 0x01 left wheel, 0x02 right wheel.
    pub over_current: u8,
}

impl BasicSensorData {
    /// Parses the sub-payload's data (exactly [`basic::LEN`] bytes, checked by the caller).
    fn parse(d: &[u8]) -> Self {
        use basic::*;
        BasicSensorData {
            timestamp: u16_in(d, TIMESTAMP),
            bumper: d[BUMPER],
            wheel_drop: d[WHEEL_DROP],
            cliff: d[CLIFF],
            left_encoder: u16_in(d, LEFT_ENCODER),
            right_encoder: u16_in(d, RIGHT_ENCODER),
            left_pwm: d[LEFT_PWM] as i8,
            right_pwm: d[RIGHT_PWM] as i8,
            buttons: d[BUTTONS],
            charger: d[CHARGER],
            battery: d[BATTERY],
            over_current: d[OVER_CURRENT],
        }
    }

    /// Emits the sub-payload (id, length, data).
    pub fn emit(&self, out: &mut Vec<u8>) {
        use basic::*;
        let mut d = [0u8; LEN as usize];
        d[TIMESTAMP].copy_from_slice(&self.timestamp.to_le_bytes());
        d[BUMPER] = self.bumper;
        d[WHEEL_DROP] = self.wheel_drop;
        d[CLIFF] = self.cliff;
        d[LEFT_ENCODER].copy_from_slice(&self.left_encoder.to_le_bytes());
        d[RIGHT_ENCODER].copy_from_slice(&self.right_encoder.to_le_bytes());
        d[LEFT_PWM] = self.left_pwm as u8;
        d[RIGHT_PWM] = self.right_pwm as u8;
        d[BUTTONS] = self.buttons;
        d[CHARGER] = self.charger;
        d[BATTERY] = self.battery;
        d[OVER_CURRENT] = self.over_current;
        out.extend_from_slice(&[ID, LEN]);
        out.extend_from_slice(&d);
    }
}

/// Emits Inertial Sensor Data: the heading and its rate in 0.01° and 0.01°/s (the unused bytes 0).
pub fn emit_inertial(angle: i16, angle_rate: i16, out: &mut Vec<u8>) {
    use inertial::*;
    let mut d = [0u8; LEN as usize];
    d[ANGLE].copy_from_slice(&angle.to_le_bytes());
    d[ANGLE_RATE].copy_from_slice(&angle_rate.to_le_bytes());
    out.extend_from_slice(&[ID, LEN]);
    out.extend_from_slice(&d);
}

/// Id 13: raw gyro samples (x, y, z) in 0.00875 °/s per digit, at most 8 per packet (the base sends 2-3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GyroSamples {
    pub frame_id: u8,
    pub count: u8,
    pub samples: [[i16; 3]; 8],
}

/// One decoded sub-payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SubPayload {
    BasicSensorData(BasicSensorData),
    /// Id 3: right, central, left signal bits.
    DockingIr {
        right: u8,
        central: u8,
        left: u8,
    },
    /// Id 4: heading in 0.01° and its rate in 0.01°/s.
    Inertial {
        angle: i16,
        angle_rate: i16,
    },
    /// Id 5: PSD ADC readings 0..4095.
    Cliff {
        right: u16,
        central: u16,
        left: u16,
    },
    /// Id 6: motor currents in 10 mA.
    Current {
        left: u8,
        right: u8,
    },
    HardwareVersion(Version),
    FirmwareVersion(Version),
    Gyro(GyroSamples),
    /// Id 16: digital inputs and four 12-bit analog inputs.
    GeneralPurposeInput {
        digital: u16,
        analog: [u16; 4],
    },
    /// Id 19.
    UniqueDeviceId([u32; 3]),
    /// Id 21: controller type and gains (×1000).
    ControllerInfo {
        kind: u8,
        p: u32,
        i: u32,
        d: u32,
    },
    /// A well-formed sub-payload of an id this decoder does not know (or EEPROM, id 15).
    Unknown {
        id: u8,
        len: u8,
    },
}

/// A payload that does not decode.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FeedbackError {
    #[error("sub-payload {id} has length {len}, expected {expected}")]
    WrongLength { id: u8, len: u8, expected: &'static str },
    #[error("malformed sub-payload: id {id} declares {len} bytes but only {remaining} remain")]
    Truncated { id: u8, len: u8, remaining: usize },
    #[error("more than {MAX_SUB_PAYLOADS} sub-payloads")]
    TooMany,
}

/// What damage on the base's port is reported as.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BaseError {
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error(transparent)]
    Feedback(#[from] FeedbackError),
}

/// The stream decoder of the base's port: frames ([`FrameFinder`]) decoded into [`Feedback`].
#[derive(Debug, Default)]
pub struct FeedbackDecoder {
    frames: FrameFinder,
}

impl FeedbackDecoder {
    pub fn new() -> Self {
        Self::default()
    }
}

impl Decoder for FeedbackDecoder {
    type Event = Feedback;
    type Error = BaseError;
    fn push(&mut self, bytes: &[u8]) {
        self.frames.push(bytes);
    }
    fn next(&mut self) -> Option<Result<Feedback, BaseError>> {
        Some(match self.frames.next()? {
            Ok(payload) => Feedback::parse(&payload).map_err(BaseError::from),
            Err(e) => Err(e.into()),
        })
    }
}

/// Emits a feedback packet holding `basic` and, when given, the inertial `heading` (0.01°): what the
/// emulated base sends.
pub fn emit_feedback(basic: &BasicSensorData, heading: Option<i16>, out: &mut Vec<u8>) {
    let mut payload = Vec::with_capacity(26);
    basic.emit(&mut payload);
    if let Some(h) = heading {
        emit_inertial(h, 0, &mut payload);
    }
    emit_packet(&payload, out);
}

/// The most sub-payloads a packet can hold (each takes at least 3 of its 255 bytes).
pub const MAX_SUB_PAYLOADS: usize = 85;

/// The sub-payloads of one feedback packet, in order (errors stop the walk, as the driver drops the rest).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Feedback {
    pub items: heapless::Vec<SubPayload, MAX_SUB_PAYLOADS>,
}

impl Feedback {
    /// Decodes a frame's payload, without allocating.
    pub fn parse(payload: &[u8]) -> Result<Feedback, FeedbackError> {
        let mut items = heapless::Vec::new();
        let mut rest = payload;
        while !rest.is_empty() {
            if rest.len() < 2 {
                return Err(FeedbackError::Truncated {
                    id: rest[0],
                    len: 0,
                    remaining: 0,
                });
            }
            let (id, len) = (rest[0], rest[1]);
            let data = &rest[2..];
            if data.len() < len as usize {
                return Err(FeedbackError::Truncated {
                    id,
                    len,
                    remaining: data.len(),
                });
            }
            items
                .push(parse_sub(id, &data[..len as usize])?)
                .map_err(|_| FeedbackError::TooMany)?;
            rest = &data[len as usize..];
        }
        Ok(Feedback { items })
    }

    pub fn basic(&self) -> Option<&BasicSensorData> {
        self.items.iter().find_map(|s| match s {
            SubPayload::BasicSensorData(b) => Some(b),
            _ => None,
        })
    }

    /// The inertial heading (0.01°), if present.
    pub fn inertial(&self) -> Option<(i16, i16)> {
        self.items.iter().find_map(|s| match s {
            SubPayload::Inertial { angle, angle_rate } => Some((*angle, *angle_rate)),
            _ => None,
        })
    }
}

fn parse_sub(id: u8, d: &[u8]) -> Result<SubPayload, FeedbackError> {
    let len = d.len() as u8;
    let wrong = |expected| Err(FeedbackError::WrongLength { id, len, expected });
    let u16_at = |k: usize| u16::from_le_bytes([d[k], d[k + 1]]);
    let u32_at = |k: usize| u32::from_le_bytes([d[k], d[k + 1], d[k + 2], d[k + 3]]);
    let version = |d: &[u8]| match d.len() {
        4 => Some(Version {
            patch: d[0],
            minor: d[1],
            major: d[2],
        }),
        // Old firmware: one u16 with the legacy encodings of kobuki_core (104 -> 1.0.4; 123 -> 1.0.0;
        // 10100/110 -> 1.1.0; 10101/111 -> 1.1.1), else its decimal digits.
        2 => {
            let v = u16::from_le_bytes([d[0], d[1]]);
            Some(match v {
                123 => Version {
                    major: 1,
                    minor: 0,
                    patch: 0,
                },
                10100 | 110 => Version {
                    major: 1,
                    minor: 1,
                    patch: 0,
                },
                10101 | 111 => Version {
                    major: 1,
                    minor: 1,
                    patch: 1,
                },
                _ => Version {
                    major: (v / 100 % 100) as u8,
                    minor: (v / 10 % 10) as u8,
                    patch: (v % 10) as u8,
                },
            })
        }
        _ => None,
    };
    Ok(match id {
        basic::ID if len == basic::LEN => SubPayload::BasicSensorData(BasicSensorData::parse(d)),
        basic::ID => return wrong("15"),
        3 if len == 3 => SubPayload::DockingIr {
            right: d[0],
            central: d[1],
            left: d[2],
        },
        3 => return wrong("3"),
        inertial::ID if len == inertial::LEN => SubPayload::Inertial {
            angle: u16_in(d, inertial::ANGLE) as i16,
            angle_rate: u16_in(d, inertial::ANGLE_RATE) as i16,
        },
        inertial::ID => return wrong("7"),
        5 if len == 6 => SubPayload::Cliff {
            right: u16_at(0),
            central: u16_at(2),
            left: u16_at(4),
        },
        5 => return wrong("6"),
        6 if len == 2 => SubPayload::Current {
            left: d[0],
            right: d[1],
        },
        6 => return wrong("2"),
        10 => SubPayload::HardwareVersion(match version(d) {
            Some(v) => v,
            None => return wrong("4 or 2"),
        }),
        11 => SubPayload::FirmwareVersion(match version(d) {
            Some(v) => v,
            None => return wrong("4 or 2"),
        }),
        13 => {
            let followed = d.get(1).copied().unwrap_or(0) as usize;
            let n = followed / 3;
            if len < 2 || followed % 3 != 0 || d.len() != 2 + 2 * followed || n > 8 {
                return wrong("2 + 6N with N <= 8");
            }
            let mut samples = [[0i16; 3]; 8];
            for (k, s) in samples.iter_mut().enumerate().take(n) {
                *s = [
                    u16_at(2 + 6 * k) as i16,
                    u16_at(4 + 6 * k) as i16,
                    u16_at(6 + 6 * k) as i16,
                ];
            }
            SubPayload::Gyro(GyroSamples {
                frame_id: d[0],
                count: n as u8,
                samples,
            })
        }
        16 if len == 16 => SubPayload::GeneralPurposeInput {
            digital: u16_at(0),
            analog: [u16_at(2), u16_at(4), u16_at(6), u16_at(8)],
        },
        16 => return wrong("16"),
        19 if len == 12 => SubPayload::UniqueDeviceId([u32_at(0), u32_at(4), u32_at(8)]),
        19 => return wrong("12"),
        21 if len == 13 => SubPayload::ControllerInfo {
            kind: d[0],
            p: u32_at(1),
            i: u32_at(5),
            d: u32_at(9),
        },
        21 => return wrong("13"),
        _ => SubPayload::Unknown { id, len },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kobuki::FrameFinder;

    /// The real 81-byte feedback packet of `captures/kobuki/rust-aarhus_feedback_frame_81B.bin`.
    const CAPTURE: &[u8] = include_bytes!("../../tests/fixtures/kobuki_feedback_81B.bin");

    #[test]
    fn the_real_capture_decodes_to_the_spec_values() {
        let mut f = FrameFinder::new();
        f.push(CAPTURE);
        let Some(Ok(payload)) = f.next() else {
            panic!("no frame")
        };
        let fb = Feedback::parse(&payload).unwrap();
        let b = fb.basic().unwrap();
        assert_eq!(
            (b.timestamp, b.left_encoder, b.right_encoder, b.battery),
            (2984, 65532, 62447, 157)
        );
        assert_eq!((b.bumper, b.wheel_drop, b.cliff, b.charger), (0, 0, 0, 0));
        assert_eq!(fb.inertial(), Some((-6245, 0)));
        assert!(fb.items.contains(&SubPayload::Cliff {
            right: 1673,
            central: 1965,
            left: 1609
        }));
        assert!(fb.items.contains(&SubPayload::Current { left: 0, right: 0 }));
        assert!(fb.items.contains(&SubPayload::DockingIr {
            right: 0,
            central: 0,
            left: 0
        }));
        let gyro = fb
            .items
            .iter()
            .find_map(|s| if let SubPayload::Gyro(g) = s { Some(*g) } else { None })
            .unwrap();
        assert_eq!((gyro.frame_id, gyro.count), (238, 2));
        assert_eq!(&gyro.samples[..2], &[[42, -110, -68], [35, -104, -71]]);
        assert!(fb.items.contains(&SubPayload::GeneralPurposeInput {
            digital: 0,
            analog: [4095; 4]
        }));
        assert_eq!(fb.items.len(), 7);
    }

    #[test]
    fn wrong_lengths_and_truncation_are_errors() {
        assert_eq!(
            Feedback::parse(&[6, 4, 0, 0, 0, 0]),
            Err(FeedbackError::WrongLength {
                id: 6,
                len: 4,
                expected: "2"
            })
        );
        assert_eq!(
            Feedback::parse(&[0xE1, 0xAA, 0x55]),
            Err(FeedbackError::Truncated {
                id: 0xE1,
                len: 0xAA,
                remaining: 1
            })
        );
        assert_eq!(
            Feedback::parse(&[99, 1, 7]).unwrap().items[..],
            [SubPayload::Unknown { id: 99, len: 1 }]
        );
        let v = Feedback::parse(&[11, 2, 104, 0]).unwrap();
        assert_eq!(
            v.items[..],
            [SubPayload::FirmwareVersion(Version {
                major: 1,
                minor: 0,
                patch: 4
            })]
        );
    }
}
