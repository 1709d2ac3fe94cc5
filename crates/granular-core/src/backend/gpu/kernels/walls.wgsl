// The wall stage of integrate/walls.rs on the device: the loads of every part reduced over the
// pebbles' wall slots in a fixed order (per workgroup, then over workgroups), the wall bodies'
// new velocities (prescribed profile, free DOFs, servo), the boundary work over the mid-step
// velocity, the move, the world shapes of the moved elements, and the clock.
//
// Wall body reals (WS): pos 0-1, angle 2, vel 3-4, omega 5, previous vel 6-7, previous omega 8,
// mass 9, inertia 10, applied force 11-12, applied moment 13, force 14-15, moment 16,
// contact stiffness 17, displacement 18-19, pose at build 20-22, extent 23, boundary work
// x 24, y 25 (cumulative), servo x 26-31, servo y 32-37 (target stress, length, thickness,
// direction, relaxation, max speed), constant profile vx, vy, omega 38-40, servo velocity memory
// x 41, y 42.

var<workgroup> part_shared: array<real, 2u * WG * NQ>;
var<workgroup> uniform_count: u32;
var<workgroup> uniform_blocks: u32;
var<workgroup> touched_parts: array<atomic<u32>, 2>;

fn reduce_energy_sums(lid: u32, q: array<real, NE>) {
    for (var a = 0u; a < NE; a++) { energy_shared[lid * NE + a] = q[a]; }
    workgroupBarrier();
    for (var half = WG / 2u; half > 0u; half /= 2u) {
        if (lid < half) {
            for (var a = 0u; a < NE; a++) {
                energy_shared[lid * NE + a] += energy_shared[(lid + half) * NE + a];
            }
        }
        workgroupBarrier();
    }
}

// Each workgroup's sums per part: the parts its pebbles touch are marked first (one barrier),
// then each touched part's sums are written to shared memory (alternating between two halves,
// so one barrier a part suffices) and summed in pebble order by NQ threads; untouched parts get
// zeros. (Barriers are what costs on a software rasteriser: a tree per part took seven.)
@compute @workgroup_size(WG)
fn wall_partial(@builtin(global_invocation_id) gid: vec3<u32>,
                @builtin(local_invocation_id) lid: vec3<u32>,
                @builtin(workgroup_id) wid: vec3<u32>) {
    if (lid.x == 0u) {
        uniform_count = simu[4];
        atomicStore(&touched_parts[0], 0u);
        atomicStore(&touched_parts[1], 0u);
    }
    let parts = workgroupUniformLoad(&uniform_count);
    let i = gid.x;
    var walls = 0u;
    if (i < simu[0]) { walls = pebu[i * PU + 3u]; }
    for (var k = 0u; k < walls; k++) {
        let slot = i * MAXW + k;
        if (wall[slot * WR + 6u] == 0.0) { continue; }
        let p = elemu[wall_elem[slot] * EU + 1u];
        atomicOr(&touched_parts[p / 32u], 1u << (p % 32u));
    }
    let mask = vec2<u32>(workgroupUniformLoad(&touched_parts[0]),
                         workgroupUniformLoad(&touched_parts[1]));
    var half = 0u;
    for (var p = 0u; p < parts; p++) {
        let out = (wid.x * parts + p) * NQ;
        if ((mask[p / 32u] & (1u << (p % 32u))) == 0u) {
            if (lid.x < NQ) { partials[out + lid.x] = 0.0; }
            continue;
        }
        var q: array<real, NQ>;
        for (var a = 0u; a < NQ; a++) { q[a] = 0.0; }
        for (var k = 0u; k < walls; k++) {
            let slot = i * MAXW + k;
            let base = slot * WR;
            let e = wall_elem[slot];
            if (elemu[e * EU + 1u] != p || wall[base + 6u] == 0.0) { continue; }
            let wb = elemu[e * EU] * WS;
            let f = v2(wall[base + 2u], wall[base + 3u]);
            let arm = v2(wall[base + 4u], wall[base + 5u]) - v2(wbody[wb], wbody[wb + 1u]);
            q[0] += f.x;
            q[1] += f.y;
            q[2] += cross2(arm, f);
            q[3] += f.x * arm.y;
            q[4] += f.y * arm.x;
            q[5] += wall[base + 6u];
        }
        let at = half * WG * NQ;
        for (var a = 0u; a < NQ; a++) { part_shared[at + lid.x * NQ + a] = q[a]; }
        workgroupBarrier();
        if (lid.x < NQ) {
            var sum: real = 0.0;
            for (var l = 0u; l < WG; l++) { sum += part_shared[at + l * NQ + lid.x]; }
            partials[out + lid.x] = sum;
        }
        half = 1u - half;
    }
}

// The servo's new velocity along its axis (integrate/walls.rs `servo_velocity`): PFC's gain,
// plus the memory `memory` of the wall's velocity `v` along the axis.
fn servo_velocity(s: u32, force_along_axis: real, v: real, memory: real, stiffness: real, dt: real) -> real {
    let target_stress = wbody[s];
    let area = wbody[s + 1u] * wbody[s + 2u];
    let direction = wbody[s + 3u];
    let max_speed = wbody[s + 5u];
    let stress = force_along_axis * direction / area;
    var speed = max_speed;
    if (stiffness > 0.0) {
        speed = wbody[s + 4u] * area / (stiffness * dt) * (target_stress - stress);
        if (memory != 0.0) { speed += memory * direction * v; }
    }
    return direction * clamp(speed, -max_speed, max_speed);
}

// VelocityProfile::at: constant, or piecewise linear through knots (t, vx, vy, omega).
fn profile_at(b: u32, t: real) -> vec3<real> {
    let u = b * WU;
    let k = b * WS;
    if (wbodyu[u + 4u] == 0u) { return vec3<real>(wbody[k + 38u], wbody[k + 39u], wbody[k + 40u]); }
    let first = wbodyu[u + 5u];
    let count = wbodyu[u + 6u];
    let last = first + count - 1u;
    if (t <= knots[first * 4u]) {
        return vec3<real>(knots[first * 4u + 1u], knots[first * 4u + 2u], knots[first * 4u + 3u]);
    }
    if (t >= knots[last * 4u]) {
        return vec3<real>(knots[last * 4u + 1u], knots[last * 4u + 2u], knots[last * 4u + 3u]);
    }
    var a = first;
    while (knots[(a + 1u) * 4u] <= t) { a++; }
    let b2 = a + 1u;
    let w = (t - knots[a * 4u]) / (knots[b2 * 4u] - knots[a * 4u]);
    let va = vec3<real>(knots[a * 4u + 1u], knots[a * 4u + 2u], knots[a * 4u + 3u]);
    let vb = vec3<real>(knots[b2 * 4u + 1u], knots[b2 * 4u + 2u], knots[b2 * 4u + 3u]);
    return va + w * (vb - va);
}

fn update_element_world(e: u32) {
    let k = e * ES;
    let wb = elemu[e * EU] * WS;
    let pos = v2(wbody[wb], wbody[wb + 1u]);
    let angle = wbody[wb + 2u];
    if (elemu[e * EU + 3u] == 0u) {
        let s = pos + rotate(v2(elem[k], elem[k + 1u]), angle);
        let en = pos + rotate(v2(elem[k + 2u], elem[k + 3u]), angle);
        elem[k + 6u] = s.x;
        elem[k + 7u] = s.y;
        elem[k + 8u] = en.x;
        elem[k + 9u] = en.y;
    } else {
        let c = pos + rotate(v2(elem[k], elem[k + 1u]), angle);
        let start_angle = elem[k + 3u] + angle;
        let sweep = elem[k + 4u];
        let sd = r_sincos(start_angle);
        let ed = r_sincos(start_angle + sweep);
        elem[k + 6u] = c.x;
        elem[k + 7u] = c.y;
        elem[k + 8u] = elem[k + 2u];
        elem[k + 9u] = start_angle;
        elem[k + 10u] = sweep;
        elem[k + 11u] = sd.y;
        elem[k + 12u] = sd.x;
        elem[k + 13u] = ed.y;
        elem[k + 14u] = ed.x;
    }
}

@compute @workgroup_size(WG)
fn wall_final(@builtin(local_invocation_id) lid: vec3<u32>) {
    if (lid.x == 0u) { uniform_count = simu[4]; uniform_blocks = simu[9]; }
    let parts = workgroupUniformLoad(&uniform_count);
    let blocks = workgroupUniformLoad(&uniform_blocks);
    // Each part's sums over the workgroups, one sum per thread, in workgroup order.
    for (var t = lid.x; t < parts * NQ; t += WG) {
        var sum: real = 0.0;
        for (var w = 0u; w < blocks; w++) { sum += partials[w * parts * NQ + t]; }
        totals[t] = sum;
    }
    storageBarrier();
    workgroupBarrier();
    if (lid.x == 0u) {
        let dt = sim[0];
        // The clock: upload time plus steps times dt (exact in f32 too, where adding dt to a
        // running time would round by up to half an ulp of the time every step).
        let time = sim[2] + real(simu[8]) * dt;
        let gravity = v2(sim[3], sim[4]);
        let half_skin = 0.5 * sim[7];
        for (var b = 0u; b < simu[3]; b++) {
            let k = b * WS;
            let u = b * WU;
            var force = v2(0.0, 0.0);
            var moment: real = 0.0;
            var fx_arm_y: real = 0.0;
            var fy_arm_x: real = 0.0;
            var stiffness: real = 0.0;
            for (var p = 0u; p < parts; p++) {
                if (simu[32u + p] != b) { continue; }
                force += v2(totals[p * NQ], totals[p * NQ + 1u]);
                moment += totals[p * NQ + 2u];
                fx_arm_y += totals[p * NQ + 3u];
                fy_arm_x += totals[p * NQ + 4u];
                stiffness += totals[p * NQ + 5u];
            }
            wbody[k + 14u] = force.x;
            wbody[k + 15u] = force.y;
            wbody[k + 16u] = moment;
            wbody[k + 17u] = stiffness;
            let prescribed = profile_at(b, time + 0.5 * dt);
            let mass = wbody[k + 9u];
            var weight = v2(0.0, 0.0);
            if (wbodyu[u + 3u] != 0u) { weight = mass * gravity; }
            let vel = v2(wbody[k + 3u], wbody[k + 4u]);
            let omega = wbody[k + 5u];
            var v_new = prescribed.xy;
            for (var axis = 0u; axis < 2u; axis++) {
                let mode = wbodyu[u + axis];
                if (mode == 1u) {
                    v_new[axis] = vel[axis]
                        + (-force[axis] + wbody[k + 11u + axis] + weight[axis]) / mass * dt;
                } else if (mode == 2u) {
                    v_new[axis] = servo_velocity(
                        k + 26u + 6u * axis, force[axis], vel[axis], wbody[k + 41u + axis], stiffness, dt,
                    );
                }
            }
            var w_new = prescribed.z;
            if (wbodyu[u + 2u] == 1u) {
                w_new = omega + (-moment + wbody[k + 13u]) / wbody[k + 10u] * dt;
            }
            let v_mid = 0.5 * (vel + v_new);
            let w_mid = 0.5 * (omega + w_new);
            wbody[k + 24u] += (force.x * v_mid.x - w_mid * fx_arm_y) * dt;
            wbody[k + 25u] += (force.y * v_mid.y + w_mid * fy_arm_x) * dt;
            wbody[k + 6u] = vel.x;
            wbody[k + 7u] = vel.y;
            wbody[k + 8u] = omega;
            wbody[k + 3u] = v_new.x;
            wbody[k + 4u] = v_new.y;
            wbody[k + 5u] = w_new;
            wbody[k] += v_new.x * dt;
            wbody[k + 1u] += v_new.y * dt;
            wbody[k + 18u] += v_new.x * dt;
            wbody[k + 19u] += v_new.y * dt;
            wbody[k + 2u] += w_new * dt;
            let moved = length(v2(wbody[k], wbody[k + 1u]) - v2(wbody[k + 20u], wbody[k + 21u]))
                + abs(wbody[k + 2u] - wbody[k + 22u]) * wbody[k + 23u];
            if (moved > half_skin) { atomicStore(&flags[0], 1u); }
        }
        sim[1] = dt;
        simu[8] += 1u;
    }
    storageBarrier();
    workgroupBarrier();
    for (var e = lid.x; e < simu[2]; e += WG) {
        let wb = elemu[e * EU] * WS;
        if (wbody[wb + 3u] != 0.0 || wbody[wb + 4u] != 0.0 || wbody[wb + 5u] != 0.0) {
            update_element_world(e);
        }
    }
}

// ---- energy sums on demand (Backend::energy) ----
@compute @workgroup_size(WG)
fn energy_partial(@builtin(global_invocation_id) gid: vec3<u32>,
                  @builtin(local_invocation_id) lid: vec3<u32>,
                  @builtin(workgroup_id) wid: vec3<u32>) {
    let i = gid.x;
    var q: array<real, NE>;
    for (var a = 0u; a < NE; a++) { q[a] = 0.0; }
    if (i < simu[0]) {
        for (var a = 0u; a < 5u; a++) { q[a] = pacc[i * PA + a]; }
    }
    if (i < simu[1]) {
        for (var a = 0u; a < 4u; a++) { q[5u + a] = bacc[i * BA + a]; }
        let k = i * BS;
        let v = v2(bod[k + 3u], bod[k + 4u]);
        q[9] = 0.5 * bod[k + 6u] * dot(v, v);
        q[10] = 0.5 * bod[k + 7u] * bod[k + 5u] * bod[k + 5u];
    }
    if (i < simu[12]) {
        q[11] = bond[i * BR + 17u];
        q[12] = bond[i * BR + 18u];
    }
    reduce_energy_sums(lid.x, q);
    if (lid.x == 0u) {
        for (var a = 0u; a < NE; a++) { partials[wid.x * NE + a] = energy_shared[a]; }
    }
}

var<workgroup> energy_shared: array<real, WG * NE>;

@compute @workgroup_size(WG)
fn energy_final(@builtin(local_invocation_id) lid: vec3<u32>) {
    if (lid.x == 0u) { uniform_blocks = (max(max(simu[0], simu[1]), simu[12]) + WG - 1u) / WG; }
    let blocks = workgroupUniformLoad(&uniform_blocks);
    var q: array<real, NE>;
    for (var a = 0u; a < NE; a++) { q[a] = 0.0; }
    for (var w = lid.x; w < blocks; w += WG) {
        for (var a = 0u; a < NE; a++) { q[a] += partials[w * NE + a]; }
    }
    reduce_energy_sums(lid.x, q);
    if (lid.x == 0u) {
        for (var a = 0u; a < NE; a++) { totals[MAX_PARTS * NQ + a] = energy_shared[a]; }
    }
}
