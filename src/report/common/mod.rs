//! What the reports share: plots ([`plot`]: the embedded font) and the machine description
//! ([`machine`]: CPU model, load average).

pub mod machine;
pub mod plot;
