//! gzip (RFC 1952) around any of the other formats: inflated (all members, as `gzip -d`
//! does), then detected again. The inflated size is capped, so a small bomb cannot fill
//! memory.

use std::io::Read;

use flate2::read::MultiGzDecoder;

/// gzip inside gzip inside gzip is as deep as it goes.
pub(crate) const MAX_DEPTH: usize = 3;
/// At most this many inflated bytes.
pub(crate) const MAX_INFLATED: u64 = 512 << 20;

/// The first `n` inflated bytes (fewer when the stream is shorter), or None when the
/// start does not inflate.
pub(crate) fn inflate_prefix(bytes: &[u8], n: usize) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    let mut decoder = MultiGzDecoder::new(bytes).take(n as u64);
    match decoder.read_to_end(&mut out) {
        Ok(_) => Some(out),
        // A stream cut short still tells what it holds.
        Err(_) if !out.is_empty() => Some(out),
        Err(_) => None,
    }
}

pub(crate) fn inflate(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    MultiGzDecoder::new(bytes)
        .take(MAX_INFLATED + 1)
        .read_to_end(&mut out)
        .map_err(|e| {
            format!(
                "the gzip stream does not inflate: {}",
                super::clean(&e.to_string(), 120)
            )
        })?;
    if out.len() as u64 > MAX_INFLATED {
        return Err(format!(
            "inflates to more than {} MiB, the most read here",
            MAX_INFLATED >> 20
        ));
    }
    Ok(out)
}
