//! What the reports share: statistics ([`stats`]), CSV ([`csv`]), plots ([`plot`]: the embedded
//! font, log-axis ticks), the JSON header and device object ([`schema`]), the machine description ([`machine`]: CPU model, load average) and
//! plain-text tables ([`table`]).

pub mod csv;
pub mod legend;
pub mod machine;
pub mod plot;
pub mod schema;
pub mod stats;
pub mod table;
