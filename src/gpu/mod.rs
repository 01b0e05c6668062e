//! Vulkan backend (ash + gpu-allocator). All `unsafe` of the crate lives here.
