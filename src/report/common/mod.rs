//! What the reports share: statistics ([`stats`]), CSV ([`csv`]), plots ([`plot`]: the embedded
//! font, log-axis ticks) and the machine description ([`machine`]: CPU model, load average).

pub mod csv;
pub mod machine;
pub mod plot;
pub mod stats;
