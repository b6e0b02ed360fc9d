//! The DejaVu Sans font (Bitstream Vera licence, `assets/DejaVuSans.LICENSE`) that both programs draw
//! their figures' text with, so that figures render on a machine without system fonts and each crate
//! packages on its own (the file lives in this crate).

/// The TrueType file.
pub static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
