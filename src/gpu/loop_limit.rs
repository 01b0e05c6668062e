//! Whether the device's driver ends long loops early, measured by a probe dispatch
//! (`shaders/test/loop_limit_probe.comp`), so messages can name the limit and tests can pin it.
//!
//! llvmpipe (Mesa's lavapipe) has such a limiter (Mesa 22.3.6, `src/gallium/auxiliary/gallivm`):
//! `lp_exec_mask_function_init` (`lp_bld_ir_common.c`) stores `LP_MAX_TGSI_LOOP_ITERATIONS`
//! (65535, `lp_bld_limits.h`) in one counter per shader function, and `lp_exec_endloop`
//! decrements it at the end of every iteration of every loop and leaves the loop unless some
//! lane is still active *and* the counter is still positive. The counter belongs to the SIMD
//! vector, not to an invocation: a compute shader runs 8 invocations of one workgroup row per
//! vector (4 with `LP_NATIVE_VECTOR_WIDTH=128`; `lp_state_cs.c`), all loops of the shader share
//! it (nested loops included, each inner iteration counts), an iteration counts once however
//! many lanes run it, and once it is spent every loop that follows runs its body once and stops.
//! The kernel itself detects that (`shaders/lib/pixel.glsl`) and marks the vector's pixels
//! [`crate::frame::Outcome::LoopLimit`]; this probe only measures the limit of one loop.

use super::context::Context;
use super::error::{GpuError, Result};
use super::tiles::DispatchConfig;

/// The probe's GLSL (`shaders/test/loop_limit_probe.comp`), compiled when a context first asks.
const PROBE_COMP: &str = include_str!("../../shaders/test/loop_limit_probe.comp");

/// Iterations the probe's loop asks for: far more than any known limiter allows.
pub const PROBE_ITERATIONS: u32 = 1 << 20;

impl Context {
    /// The most iterations the driver lets one loop of a kernel run, measured once per context
    /// by a probe dispatch (one invocation, one loop of [`PROBE_ITERATIONS`]); `None` when the
    /// loop ran to its end (no limiter seen). 65535 on llvmpipe, whose limit counts every loop
    /// of a SIMD vector of invocations together (see the module documentation).
    pub fn loop_limit(&self) -> Result<Option<u32>> {
        let mut known = self.loop_limit.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(limit) = *known {
            return Ok(limit);
        }
        let words = crate::codegen::compile_glsl("loop_limit_probe.comp", PROBE_COMP)
            .map_err(|e| GpuError::InvalidKernel(format!("the loop-limit probe: {e}")))?;
        let kernel = self.pipeline(&words, [1, 1])?;
        let config = DispatchConfig {
            tile: [1, 1],
            tiles_per_batch: 1,
            in_flight: 1,
            flags: PROBE_ITERATIONS,
        };
        let ran = self.render(&kernel, 1, 1, &config, &mut |_, _| {})?.records[0].steps;
        let limit = (ran < PROBE_ITERATIONS).then_some(ran);
        *known = Some(limit);
        Ok(limit)
    }
}
