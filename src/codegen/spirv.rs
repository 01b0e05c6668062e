//! A small SPIR-V word parser: which specialization constants the workgroup size of a compute
//! module uses (kajiya-style reflection, so the host's dispatch maths cannot drift from the
//! shader's `local_size_*_id` layout).

use std::collections::HashMap;

use super::error::{CodegenError, Result};

const MAGIC: u32 = 0x0723_0203;
const OP_EXECUTION_MODE: u32 = 16;
const OP_CONSTANT: u32 = 43;
const OP_CONSTANT_COMPOSITE: u32 = 44;
const OP_SPEC_CONSTANT: u32 = 50;
const OP_SPEC_CONSTANT_COMPOSITE: u32 = 51;
const OP_DECORATE: u32 = 71;
const OP_EXECUTION_MODE_ID: u32 = 331;
const DECORATION_SPEC_ID: u32 = 1;
const DECORATION_BUILT_IN: u32 = 11;
const BUILT_IN_WORKGROUP_SIZE: u32 = 25;
const MODE_LOCAL_SIZE: u32 = 17;
const MODE_LOCAL_SIZE_ID: u32 = 38;

/// The workgroup size of a compute module as its SPIR-V declares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LocalSizeIds {
    /// Per dimension (x, y, z): the specialization constant id that sets it, or `None` where the
    /// size is a plain constant.
    pub spec_ids: [Option<u32>; 3],
    /// Per dimension: the size used when nothing is specialised (the constant's default value).
    pub defaults: [u32; 3],
}

/// Reads which specialization constant ids a module's workgroup size uses: through the
/// `WorkgroupSize` built-in (`OpDecorate … BuiltIn WorkgroupSize` on a (spec) constant composite,
/// what glslang emits for `local_size_x_id` when targeting Vulkan 1.1), or an
/// `OpExecutionModeId … LocalSizeId`, or a literal `LocalSize` (no spec ids).
pub fn spirv_local_size_ids(spirv: &[u32]) -> Result<LocalSizeIds> {
    if spirv.len() < 5 {
        return Err(CodegenError::Spirv(format!(
            "{} words is shorter than the 5-word header",
            spirv.len()
        )));
    }
    if spirv[0] != MAGIC {
        return Err(CodegenError::Spirv(format!(
            "bad magic number {:#010x}",
            spirv[0]
        )));
    }
    let mut spec_id: HashMap<u32, u32> = HashMap::new();
    let mut value: HashMap<u32, u32> = HashMap::new();
    let mut composite: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut workgroup_builtin = None;
    let mut local_size_ids = None;
    let mut local_size = None;
    let mut at = 5;
    while at < spirv.len() {
        let word = spirv[at];
        let count = (word >> 16) as usize;
        let opcode = word & 0xffff;
        if count == 0 || at + count > spirv.len() {
            return Err(CodegenError::Spirv(format!(
                "instruction at word {at} has a bad word count {count}"
            )));
        }
        let ops = &spirv[at + 1..at + count];
        match opcode {
            OP_DECORATE if ops.len() >= 3 => match ops[1] {
                DECORATION_SPEC_ID => {
                    spec_id.insert(ops[0], ops[2]);
                }
                DECORATION_BUILT_IN if ops[2] == BUILT_IN_WORKGROUP_SIZE => {
                    workgroup_builtin = Some(ops[0]);
                }
                _ => {}
            },
            OP_EXECUTION_MODE if ops.len() >= 5 && ops[1] == MODE_LOCAL_SIZE => {
                local_size = Some([ops[2], ops[3], ops[4]]);
            }
            OP_EXECUTION_MODE_ID if ops.len() >= 5 && ops[1] == MODE_LOCAL_SIZE_ID => {
                local_size_ids = Some([ops[2], ops[3], ops[4]]);
            }
            OP_CONSTANT | OP_SPEC_CONSTANT if ops.len() >= 3 => {
                value.insert(ops[1], ops[2]);
            }
            OP_CONSTANT_COMPOSITE | OP_SPEC_CONSTANT_COMPOSITE if ops.len() >= 2 => {
                composite.insert(ops[1], ops[2..].to_vec());
            }
            _ => {}
        }
        at += count;
    }
    let from_ids = |ids: [u32; 3]| -> Result<LocalSizeIds> {
        let mut out = LocalSizeIds {
            spec_ids: [None; 3],
            defaults: [1; 3],
        };
        for (i, id) in ids.iter().enumerate() {
            out.spec_ids[i] = spec_id.get(id).copied();
            out.defaults[i] = *value.get(id).ok_or_else(|| {
                CodegenError::Spirv(format!("workgroup size component %{id} is not a constant"))
            })?;
        }
        Ok(out)
    };
    if let Some(id) = workgroup_builtin {
        let parts = composite.get(&id).ok_or_else(|| {
            CodegenError::Spirv(format!("WorkgroupSize %{id} is not a constant composite"))
        })?;
        let ids: [u32; 3] = parts.as_slice().try_into().map_err(|_| {
            CodegenError::Spirv(format!("WorkgroupSize has {} components", parts.len()))
        })?;
        return from_ids(ids);
    }
    if let Some(ids) = local_size_ids {
        return from_ids(ids);
    }
    if let Some(sizes) = local_size {
        return Ok(LocalSizeIds {
            spec_ids: [None; 3],
            defaults: sizes,
        });
    }
    Err(CodegenError::Spirv(
        "no LocalSize, LocalSizeId or WorkgroupSize in the module".to_string(),
    ))
}

/// SPIR-V bytes (little-endian, as read from a `.spv` file) as words.
pub fn spirv_words(bytes: &[u8]) -> Result<Vec<u32>> {
    if bytes.len() % 4 != 0 {
        return Err(CodegenError::Spirv(format!(
            "{} bytes is not a whole number of words",
            bytes.len()
        )));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}
