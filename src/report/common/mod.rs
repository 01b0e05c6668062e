//! What the reports share: statistics ([`stats`]), CSV ([`csv`]), plots ([`plot`]: the embedded
//! font, log-axis ticks), the machine description ([`machine`]: CPU model, load average) and
//! plain-text tables ([`table`]).

pub mod csv;
pub mod machine;
pub mod plot;
pub mod stats;
pub mod table;
