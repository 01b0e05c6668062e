//! The SPIR-V validator of SPIRV-Tools (`spvValidateBinary`), which the build already links
//! statically for shaderc (`.cargo/config.toml`): every module is validated for the Vulkan
//! environment of its SPIR-V version before it reaches a driver, so a cut or corrupted module is
//! an error with the validator's message, not a crash inside the driver.

use std::collections::BTreeSet;
use std::ffi::{CStr, c_char, c_void};
use std::sync::Mutex;

use super::error::{GpuError, Result};
use crate::files::sealed::{self, Key};

/// `spv_target_env` values (libspirv.h).
const SPV_ENV_VULKAN_1_1: u32 = 18;
const SPV_ENV_VULKAN_1_1_SPIRV_1_4: u32 = 21;
const SPV_ENV_VULKAN_1_2: u32 = 23;
const SPV_ENV_VULKAN_1_3: u32 = 25;

/// `spv_position_t`.
#[repr(C)]
struct SpvPosition {
    line: usize,
    column: usize,
    index: usize,
}

/// `spv_diagnostic_t`.
#[repr(C)]
struct SpvDiagnostic {
    position: SpvPosition,
    error: *const c_char,
    is_text_source: bool,
}

unsafe extern "C" {
    fn spvContextCreate(env: u32) -> *mut c_void;
    fn spvContextDestroy(context: *mut c_void);
    fn spvValidateBinary(
        context: *const c_void,
        words: *const u32,
        num_words: usize,
        diagnostic: *mut *mut SpvDiagnostic,
    ) -> i32;
    fn spvDiagnosticDestroy(diagnostic: *mut SpvDiagnostic);
}

/// The Vulkan environment whose SPIR-V version the module declares (header word 1).
fn target_env(version: u32) -> Option<u32> {
    match (version >> 16) & 0xff {
        1 => match (version >> 8) & 0xff {
            0..=3 => Some(SPV_ENV_VULKAN_1_1),
            4 => Some(SPV_ENV_VULKAN_1_1_SPIRV_1_4),
            5 => Some(SPV_ENV_VULKAN_1_2),
            6 => Some(SPV_ENV_VULKAN_1_3),
            _ => None,
        },
        _ => None,
    }
}

/// SHA-256s of the modules that passed, so a module is validated once per process (a kernel
/// from the disk cache is checked on load and again when its pipeline is made).
static VALIDATED: Mutex<BTreeSet<Key>> = Mutex::new(BTreeSet::new());

/// Validates a SPIR-V module with SPIRV-Tools for the Vulkan environment of its version (once
/// per module and process); the error carries the validator's message and the word it points
/// at.
pub fn validate_spirv(words: &[u32]) -> Result<()> {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    let key = sealed::key(&[b"validated SPIR-V", &bytes]);
    let seen = |k: &Key| {
        VALIDATED
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .contains(k)
    };
    if seen(&key) {
        return Ok(());
    }
    validate_uncached(words)?;
    VALIDATED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(key);
    Ok(())
}

/// [`validate_spirv`] without the memo.
fn validate_uncached(words: &[u32]) -> Result<()> {
    let bad = |m: String| Err(GpuError::InvalidKernel(m));
    if words.len() < 5 || words[0] != 0x0723_0203 {
        return bad("not a SPIR-V module (no SPIR-V header)".into());
    }
    let Some(env) = target_env(words[1]) else {
        return bad(format!(
            "SPIR-V version {}.{} is not one Vulkan accepts",
            (words[1] >> 16) & 0xff,
            (words[1] >> 8) & 0xff
        ));
    };
    // SAFETY: a context for a valid target environment; destroyed below, used only here.
    let context = unsafe { spvContextCreate(env) };
    if context.is_null() {
        return bad("SPIRV-Tools could not create a validator context".into());
    }
    let mut diagnostic: *mut SpvDiagnostic = std::ptr::null_mut();
    // SAFETY: `words` is a live slice of `words.len()` u32s; the context is live; the
    // validator writes a diagnostic it allocates (or none) into `diagnostic`.
    let result =
        unsafe { spvValidateBinary(context, words.as_ptr(), words.len(), &mut diagnostic) };
    let message = if diagnostic.is_null() {
        None
    } else {
        // SAFETY: a diagnostic made by the validator: its `error` is null or a NUL-terminated
        // string it owns until the diagnostic is destroyed (right after the copy).
        unsafe {
            let d = &*diagnostic;
            let text = (!d.error.is_null())
                .then(|| CStr::from_ptr(d.error).to_string_lossy().into_owned());
            let at = d.position.index;
            spvDiagnosticDestroy(diagnostic);
            text.map(|t| format!("{t} (at word {at})"))
        }
    };
    // SAFETY: the context was created above and nothing uses it any more.
    unsafe { spvContextDestroy(context) };
    if result == 0 {
        Ok(())
    } else {
        bad(format!(
            "the SPIR-V does not pass validation (SPIRV-Tools, result {result}): {}",
            message.unwrap_or_else(|| "no message".into())
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_validator_accepts_compiled_kernels_and_refuses_cut_ones() {
        let words = crate::codegen::compile_glsl(
            "loop_limit_probe.comp",
            include_str!("../../shaders/test/loop_limit_probe.comp"),
        )
        .unwrap();
        validate_spirv(&words).unwrap();
        // Cut at every instruction boundary past the header: each cut module is refused.
        let mut i = 5;
        let mut cuts = 0;
        while i < words.len() {
            let e = validate_spirv(&words[..i]).unwrap_err().to_string();
            assert!(e.contains("does not pass validation"), "cut at {i}: {e}");
            cuts += 1;
            i += (words[i] >> 16) as usize;
        }
        assert!(cuts > 10, "{cuts} cuts");
        // An id bound below the ids the module uses.
        let mut bad = words.clone();
        bad[3] = 1;
        let e = validate_spirv(&bad).unwrap_err().to_string();
        assert!(e.contains("does not pass validation"), "{e}");
    }
}
