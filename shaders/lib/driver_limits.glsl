// driver_limits.glsl — two guards against what SIMD-on-CPU drivers do with a compute shader
// (found on llvmpipe, Mesa 22.3.6; the sources are cited in src/gpu/loop_limit.rs and the README).
// Needs abi.glsl (pc.pad, always 0, hides values from the compiler) and
// GL_KHR_shader_subgroup_ballot.

// Lanes past the workgroup's size. llvmpipe runs a workgroup row in SIMD vectors of 8 lanes
// (lp_state_cs.c); when the width is not a multiple of 8 the last vector's spare lanes (local x
// from the width up) run the shader too: their stores are masked, but their loops keep the vector
// looping (lp_exec_endloop tests only the execution mask, which does not hold them) and their
// storage-buffer loads are skipped, so a loop over scene data may never end for them and spends
// the whole loop limiter (loops_were_cut). Leaving at once takes them out of every loop. The pad
// keeps the compiler, which knows local x < width, from deleting the test. At width 1 the
// compiler folds local x to 0 in every lane, so the spare lanes are found as the lanes missing
// from a ballot of all lanes: llvmpipe's ballot (emit_ballot) holds only the lanes of its
// execution mask with the workgroup's partial mask (mask_vec in lp_bld_nir_soa.c). On a driver
// without spare lanes every invocation is in its own ballot and nothing leaves.
bool outside_workgroup() {
    return gl_LocalInvocationID.x + pc.pad >= gl_WorkGroupSize.x
        || gl_LocalInvocationID.y + pc.pad >= gl_WorkGroupSize.y
        || !subgroupBallotBitExtract(subgroupBallot(true), gl_SubgroupInvocationID);
}

// Whether the driver ended a loop of this invocation early. llvmpipe counts the iterations of
// every loop of a SIMD vector together and, after LP_MAX_TGSI_LOOP_ITERATIONS (65535), ends
// every loop after its first pass (lp_bld_ir_common.c): a loop asked for two passes then runs
// one. Called after all other loops of the invocation, it sees a limit spent anywhere before.
// Its count comes from pc.pad, so no compiler can unroll or fold it; it spends two iterations,
// and so also reports the limit when exactly one was left (a false alarm, never a missed one).
bool loops_were_cut() {
    uint passes = 0u;
    for (uint i = 0u; i < 2u + pc.pad; i++) {
        passes += 1u;
    }
    return passes != 2u + pc.pad;
}
