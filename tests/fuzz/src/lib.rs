//! What the fuzz targets share: feeding a stream decoder in pieces, so that each target can check that the
//! pieces' sizes do not change what comes out.

use rpl_runtime::codec::Decoder;

/// The largest piece fed at once (a piece size is one input byte: 255): below every decoder's input capacity (the smallest, the Kobuki frame finder's,
/// holds 1,024 bytes), so that no piece overflows a buffer that was drained after the last.
pub const MAX_PIECE: usize = u8::MAX as usize;

/// The intact messages `decoder` finds in `stream` fed in pieces whose sizes come from `sizes` (cycled; 0 read
/// as 1), draining it after each piece; and how many damage reports came out.
pub fn feed<D: Decoder>(mut decoder: D, stream: &[u8], sizes: &[u8]) -> (Vec<D::Event>, usize) {
    let mut events = Vec::new();
    let mut errors = 0;
    let mut at = 0;
    let mut k = 0;
    while at < stream.len() {
        let size = sizes
            .get(k % sizes.len().max(1))
            .map_or(MAX_PIECE, |&s| (s as usize).clamp(1, MAX_PIECE));
        let end = (at + size).min(stream.len());
        decoder.push(&stream[at..end]);
        at = end;
        k += 1;
        while let Some(event) = decoder.next() {
            match event {
                Ok(e) => events.push(e),
                Err(_) => errors += 1,
            }
        }
    }
    (events, errors)
}

/// Splits a fuzz input into the piece sizes (its first byte says how many) and the stream.
pub fn split(data: &[u8]) -> (&[u8], &[u8]) {
    let Some((&n, rest)) = data.split_first() else {
        return (&[], &[]);
    };
    let n = (n as usize % 8).min(rest.len());
    rest.split_at(n)
}

/// The property of a stream decoder: the intact messages are the same whether the bytes come one at a time,
/// all in the largest pieces, or in the input's own piece sizes.
pub fn same_in_any_pieces<D, E>(new: impl Fn() -> D, data: &[u8])
where
    D: Decoder<Event = E>,
    E: PartialEq + core::fmt::Debug,
{
    let (sizes, stream) = split(data);
    let (one, _) = feed(new(), stream, &[1]);
    let (large, _) = feed(new(), stream, &[u8::MAX]);
    let (given, _) = feed(new(), stream, sizes);
    assert_eq!(one, large, "one byte at a time against large pieces");
    assert_eq!(one, given, "one byte at a time against pieces of {sizes:?}");
}
