//! Fixed-capacity UTF-8 text that can live in shared memory.
//!
//! Unlike a `String` it has no pointer, and unlike a trusting string view it never reads
//! past its capacity: a peer process can write any bytes, so [`FixedText::as_str`] checks
//! the length and the UTF-8 before handing out a `&str`.

use iceoryx2::prelude::ZeroCopySend;

/// Text of at most `N` bytes.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
pub struct FixedText<const N: usize> {
    len: u32,
    bytes: [u8; N],
}

/// The text is longer than its field's capacity.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("text of {len} bytes does not fit in {capacity} bytes")]
pub struct TextTooLong {
    pub len: usize,
    pub capacity: usize,
}

impl<const N: usize> FixedText<N> {
    /// Largest length in bytes.
    pub const CAPACITY: usize = N;

    /// Empty text.
    pub const fn empty() -> Self {
        Self {
            len: 0,
            bytes: [0; N],
        }
    }

    /// `text`, or an error when it does not fit.
    pub fn new(text: &str) -> Result<Self, TextTooLong> {
        if text.len() > N {
            return Err(TextTooLong {
                len: text.len(),
                capacity: N,
            });
        }
        let mut out = Self::empty();
        out.bytes[..text.len()].copy_from_slice(text.as_bytes());
        out.len = text.len() as u32;
        Ok(out)
    }

    /// `text` cut at a character boundary to fit (for human-readable reasons).
    pub fn truncated(text: &str) -> Self {
        let mut end = text.len().min(N);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        Self::new(&text[..end]).unwrap_or(Self::empty())
    }

    /// The text, or `None` when the length exceeds the capacity or the bytes are not UTF-8
    /// (only a misbehaving peer can produce either).
    pub fn as_str(&self) -> Option<&str> {
        let len = self.len as usize;
        if len > N {
            return None;
        }
        std::str::from_utf8(&self.bytes[..len]).ok()
    }

    /// The text, with a placeholder for invalid content (for logs).
    pub fn to_display(&self) -> &str {
        self.as_str().unwrap_or("<invalid text>")
    }
}

impl<const N: usize> Default for FixedText<N> {
    fn default() -> Self {
        Self::empty()
    }
}

impl<const N: usize> std::fmt::Debug for FixedText<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.to_display())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_overlong_text() {
        let t = FixedText::<8>::new("arm1").unwrap();
        assert_eq!(t.as_str(), Some("arm1"));
        assert_eq!(
            FixedText::<4>::new("arm12"),
            Err(TextTooLong {
                len: 5,
                capacity: 4
            })
        );
    }

    #[test]
    fn truncation_respects_character_boundaries() {
        // "é" is two bytes: cutting at 3 bytes must not split it.
        let t = FixedText::<3>::truncated("aéé");
        assert_eq!(t.as_str(), Some("aé"));
    }

    #[test]
    fn corrupt_length_or_bytes_are_detected() {
        let mut t = FixedText::<4>::new("ok").unwrap();
        t.len = 99;
        assert_eq!(t.as_str(), None);
        let mut t = FixedText::<4>::new("ok").unwrap();
        t.bytes[0] = 0xff;
        assert_eq!(t.as_str(), None);
    }
}
