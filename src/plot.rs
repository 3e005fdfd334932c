//! Shared plotting setup: the embedded font (so text never depends on the
//! system's fontconfig) and the colours of the figures.
use std::sync::Once;

use plotters::style::FontStyle;

static FONT: Once = Once::new();

/// Registers the embedded DejaVu Sans as `sans-serif` (once per process).
pub fn register_font() {
    FONT.call_once(|| {
        // The embedded font always parses; a failure would only lose text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        );
    });
}
