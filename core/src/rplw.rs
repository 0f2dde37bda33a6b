//! The `.rplw` policy file: the weights with everything needed to run them as they were trained.
//!
//! ```text
//! "RPLW"                    4 bytes, the magic
//! version                   postcard varint u16 (this is version 2; version 1 files are still read)
//! sizes                     obs, hidden1, hidden2, lstm, action: postcard varint u16 each (obs: the layout's)
//! layout                    postcard varint: 0 paper (21 values), 1 motion (27); not in version 1 (paper)
//! params                    Params: 20 f32, little-endian
//! metadata                  seed u64, iteration u32, sigma f32, datasets str, note str (postcard)
//! weights                   postcard byte string: varint length, then every stored f32 little-endian
//!                           in the flat order of crate::policy
//! crc32                     4 bytes little-endian, CRC-32/ISO-HDLC of every byte before it
//! ```
//!
//! The stored weights are those the layout uses: for the motion layout all of [`N_PARAMS`]; for the paper
//! layout the same without the input normalisation and first-layer rows of the 6 motion inputs (the
//! paper's 21-input network exactly, as version 1 stored it). Decoding fills those rows with zeros, so a
//! paper-layout policy gives the motion inputs no weight.
//!
//! Decoding never panics: a file that is truncated, foreign, of another version, of other layer sizes,
//! corrupted or followed by extra bytes is a typed [`RplwError`]. The checks run in that order, so a flipped
//! byte in the magic says "not an rplw file" and any other flipped byte says "checksum".

use crate::observation::{Layout, OBS_DIM};
use crate::params::Params;
use crate::policy::{layout as flat, PolicyWeights, ACT, H1, H2, LSTM, N_PARAMS};
use core::ops::Range;
use serde::{Deserialize, Serialize};

pub const MAGIC: [u8; 4] = *b"RPLW";
pub const VERSION: u16 = 2;
// Slice-by-16 tables (16 KiB): decoding checks 221 KB per file. Firmware embeds baked weights and never links
// the decoder, so the tables cost it nothing.
const CRC: crc::Crc<u32, crc::Table<16>> = crc::Crc::<u32, crc::Table<16>>::new(&crc::CRC_32_ISO_HDLC);

/// The network's layer sizes as recorded in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LayerSizes {
    pub obs: u16,
    pub hidden1: u16,
    pub hidden2: u16,
    pub lstm: u16,
    pub action: u16,
}

impl LayerSizes {
    /// The sizes this build of rpl-core runs (the paper's, with the motion layout's input width).
    pub const COMPILED: LayerSizes = LayerSizes::of(Layout::Motion);

    /// The sizes a file of `layout` records.
    pub const fn of(layout: Layout) -> LayerSizes {
        LayerSizes {
            obs: layout.dim() as u16,
            hidden1: H1 as u16,
            hidden2: H2 as u16,
            lstm: LSTM as u16,
            action: ACT as u16,
        }
    }
}

/// The parts of the flat parameter vector a file of `layout` stores, in order.
fn stored(layout: Layout) -> [Range<usize>; 4] {
    let dim = layout.dim();
    [
        flat::OBS_SHIFT.start..flat::OBS_SHIFT.start + dim,
        flat::OBS_SCALE.start..flat::OBS_SCALE.start + dim,
        flat::W1.start..flat::W1.start + dim * H1,
        flat::B1.start..N_PARAMS,
    ]
}

/// The number of f32 a file of `layout` stores.
pub fn stored_params(layout: Layout) -> usize {
    stored(layout).iter().map(|r| r.len()).sum()
}

/// Where the weights came from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metadata<'a> {
    /// The training run's seed.
    pub seed: u64,
    /// The training iteration these weights are the result of.
    pub iteration: u32,
    /// The Gaussian's σ at that iteration (evaluation uses the mean).
    pub sigma: f32,
    /// The training scenes, comma-separated.
    pub datasets: &'a str,
    /// Free text (the tool and command that wrote the file).
    pub note: &'a str,
}

#[derive(Serialize, Deserialize)]
struct Header<'a> {
    magic: [u8; 4],
    version: u16,
    sizes: LayerSizes,
    layout: Layout,
    params: Params,
    #[serde(borrow)]
    meta: Metadata<'a>,
}

/// Version 1's header: no layout (the paper's).
#[derive(Serialize, Deserialize)]
struct HeaderV1<'a> {
    magic: [u8; 4],
    version: u16,
    sizes: LayerSizes,
    params: Params,
    #[serde(borrow)]
    meta: Metadata<'a>,
}

/// What is wrong with a policy file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RplwError {
    /// Shorter than the smallest possible file, or the weights are cut short.
    Truncated { len: usize },
    /// Does not start with "RPLW".
    NotRplw,
    /// Written in a format version this build does not read.
    UnsupportedVersion { found: u16 },
    /// The CRC-32 of the contents does not match the stored one.
    ChecksumMismatch { stored: u32, computed: u32 },
    /// The checksum matches but the contents do not decode (a writer bug, not corruption).
    Malformed,
    /// The file's network has other layer sizes than this build runs for its layout.
    SizeMismatch { found: LayerSizes },
    /// The output buffer is too small to encode into.
    BufferTooSmall { needed: usize },
    /// A weight or a Params value is a NaN or an infinity.
    NotFinite,
}

impl core::fmt::Display for RplwError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RplwError::Truncated { len } => write!(f, "truncated policy file ({len} bytes)"),
            RplwError::NotRplw => write!(f, "not an .rplw policy file (bad magic)"),
            RplwError::UnsupportedVersion { found } => {
                write!(
                    f,
                    "policy file format version {found}, this build reads versions 1 to {VERSION}"
                )
            }
            RplwError::ChecksumMismatch { stored, computed } => {
                write!(
                    f,
                    "policy file is corrupted (CRC-32 stored {stored:08x}, computed {computed:08x})"
                )
            }
            RplwError::Malformed => write!(f, "policy file has a valid checksum but does not decode"),
            RplwError::SizeMismatch { found } => write!(
                f,
                "policy file has layer sizes {}-{}-{}-lstm{}-{}, this build runs {}|{}-{}-{}-lstm{}-{}",
                found.obs,
                found.hidden1,
                found.hidden2,
                found.lstm,
                found.action,
                Layout::Paper.dim(),
                OBS_DIM,
                H1,
                H2,
                LSTM,
                ACT
            ),
            RplwError::BufferTooSmall { needed } => write!(f, "output buffer too small ({needed} bytes needed)"),
            RplwError::NotFinite => write!(f, "policy file holds a NaN or infinite weight or parameter"),
        }
    }
}

impl core::error::Error for RplwError {}

/// What a decoded file says besides the weights (borrowing its strings from the file's bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RplwInfo<'a> {
    /// The file's format version (1 or 2).
    pub version: u16,
    /// The observation the policy takes.
    pub layout: Layout,
    pub params: Params,
    pub meta: Metadata<'a>,
    /// The stored CRC-32 (verified).
    pub checksum: u32,
}

fn header<'a>(layout: Layout, params: &Params, meta: &Metadata<'a>) -> Header<'a> {
    Header {
        magic: MAGIC,
        version: VERSION,
        sizes: LayerSizes::of(layout),
        layout,
        params: *params,
        meta: *meta,
    }
}

/// The exact length of the encoding of `meta`'s file.
pub fn encoded_len(layout: Layout, params: &Params, meta: &Metadata<'_>) -> usize {
    let header = header(layout, params, meta);
    let bytes = 4 * stored_params(layout);
    let h = postcard::experimental::serialized_size(&header).unwrap_or(0);
    let l = postcard::experimental::serialized_size(&bytes).unwrap_or(0);
    h + l + bytes + 4
}

/// Writes the file of a policy taking `layout`'s observation into `out`, returning its length. A paper-layout
/// file leaves out the motion inputs' weights (see the module docs).
pub fn encode(
    weights: &PolicyWeights,
    layout: Layout,
    params: &Params,
    meta: &Metadata<'_>,
    out: &mut [u8],
) -> Result<usize, RplwError> {
    let needed = encoded_len(layout, params, meta);
    if out.len() < needed {
        return Err(RplwError::BufferTooSmall { needed });
    }
    // What decode refuses is not written.
    if !stored(layout)
        .into_iter()
        .flat_map(|r| weights.flat[r].iter())
        .all(|v| v.is_finite())
    {
        return Err(RplwError::NotFinite);
    }
    let header = header(layout, params, meta);
    let mut at = postcard::to_slice(&header, out)
        .map_err(|_| RplwError::BufferTooSmall { needed })?
        .len();
    at += postcard::to_slice(&(4 * stored_params(layout)), &mut out[at..])
        .map_err(|_| RplwError::BufferTooSmall { needed })?
        .len();
    for v in stored(layout).into_iter().flat_map(|r| weights.flat[r].iter()) {
        out[at..at + 4].copy_from_slice(&v.to_le_bytes());
        at += 4;
    }
    let crc = CRC.checksum(&out[..at]);
    out[at..at + 4].copy_from_slice(&crc.to_le_bytes());
    Ok(at + 4)
}

/// Checks and decodes a file, writing its weights into `weights` (left unchanged on error).
pub fn decode<'a>(bytes: &'a [u8], weights: &mut PolicyWeights) -> Result<RplwInfo<'a>, RplwError> {
    let len = bytes.len();
    // magic + version + 5 sizes + 20 f32 params + the smallest metadata + the checksum.
    if len < 4 + 1 + 5 + 80 + 8 + 4 {
        return Err(if bytes.len() >= 4 && bytes[..4] != MAGIC {
            RplwError::NotRplw
        } else {
            RplwError::Truncated { len }
        });
    }
    if bytes[..4] != MAGIC {
        return Err(RplwError::NotRplw);
    }
    let (version, _) = postcard::take_from_bytes::<u16>(&bytes[4..]).map_err(|_| RplwError::Malformed)?;
    if version != 1 && version != VERSION {
        return Err(RplwError::UnsupportedVersion { found: version });
    }
    let (body, tail) = bytes.split_at(len - 4);
    let stored_crc = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    let computed = CRC.checksum(body);
    // Under cargo-fuzz (`cfg(fuzzing)`) checksums pass, so that the fuzzer reaches the parsing behind them.
    if stored_crc != computed && !cfg!(fuzzing) {
        return Err(RplwError::ChecksumMismatch {
            stored: stored_crc,
            computed,
        });
    }
    let (header, rest) = if version == 1 {
        let (h, rest) = postcard::take_from_bytes::<HeaderV1<'a>>(body).map_err(|_| RplwError::Malformed)?;
        let header = Header {
            magic: h.magic,
            version: h.version,
            sizes: h.sizes,
            layout: Layout::Paper,
            params: h.params,
            meta: h.meta,
        };
        (header, rest)
    } else {
        postcard::take_from_bytes::<Header<'a>>(body).map_err(|_| RplwError::Malformed)?
    };
    if header.sizes != LayerSizes::of(header.layout) {
        return Err(RplwError::SizeMismatch { found: header.sizes });
    }
    let (raw, rest) = postcard::take_from_bytes::<&'a [u8]>(rest).map_err(|_| RplwError::Malformed)?;
    if raw.len() != 4 * stored_params(header.layout) || !rest.is_empty() {
        return Err(RplwError::Malformed);
    }
    // Found by the `rplw` fuzz target (tests/fuzz): a file whose weights or Params hold a NaN or an infinity
    // decoded, and would have driven the robot with NaN commands.
    let finite = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]).is_finite();
    // Params is 20 f32s (postcard writes each as its 4 bytes).
    let mut params_bytes = [0u8; 4 * 20];
    let params_ok = postcard::to_slice(&header.params, &mut params_bytes)
        .is_ok_and(|written| written.len() == 4 * 20 && written.chunks_exact(4).all(finite));
    if !params_ok || !raw.chunks_exact(4).all(finite) {
        return Err(RplwError::NotFinite);
    }
    weights.flat.fill(0.0);
    let targets = stored(header.layout).into_iter().flatten();
    for (i, b) in targets.zip(raw.chunks_exact(4)) {
        weights.flat[i] = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    }
    Ok(RplwInfo {
        version,
        layout: header.layout,
        params: header.params,
        meta: header.meta,
        checksum: stored_crc,
    })
}

/// The CRC-32 this format uses, for tools that report or bake it.
pub fn crc32(bytes: &[u8]) -> u32 {
    CRC.checksum(bytes)
}

/// A decoded policy file that owns its weights: what the trainer's and the robot's loaders hold (the `alloc`
/// feature; the firmware runs over static weights instead).
#[cfg(feature = "alloc")]
pub struct Policy {
    pub weights: alloc::boxed::Box<PolicyWeights>,
    /// The observation the policy takes.
    pub layout: Layout,
    /// The Params the policy was trained with (the robot's only source of ranges, fields of view, limits).
    pub params: Params,
    pub seed: u64,
    pub iteration: u32,
    pub sigma: f32,
    pub datasets: alloc::string::String,
    pub note: alloc::string::String,
    /// The file's CRC-32 (verified), which recordings name.
    pub checksum: u32,
}

#[cfg(feature = "alloc")]
impl Policy {
    /// Decodes a `.rplw` file; a damaged or foreign file is an error, never a half-loaded policy.
    pub fn decode(bytes: &[u8]) -> Result<Policy, RplwError> {
        use alloc::borrow::ToOwned;
        let mut weights = alloc::boxed::Box::new(PolicyWeights::zeroed());
        let info = decode(bytes, &mut weights)?;
        Ok(Policy {
            layout: info.layout,
            params: info.params,
            seed: info.meta.seed,
            iteration: info.meta.iteration,
            sigma: info.meta.sigma,
            datasets: info.meta.datasets.to_owned(),
            note: info.meta.note.to_owned(),
            checksum: info.checksum,
            weights,
        })
    }
}
