// The broad phase on the device: pebbles binned into a hashed cell grid by a counting sort
// (count, prefix sum, scatter), then each pebble's row of partners j > i within
// r_i + r_j + skin, sorted by j (so rows, and every sum over them, are independent of the
// atomics' order), with the contact history carried over from the old row by partner.
//
// The whole sequence is recorded into every step; `plan_rebuild` runs first and writes the
// workgroup counts of the rebuild's dispatches (dispatched indirectly): the full counts when the
// rebuild flag is set, zero otherwise, so a step without a rebuild launches no rebuild
// workgroups at all (on a software rasteriser each launched dispatch costs ~0.1 ms). Every
// rebuild kernel still returns at once unless the flag is set.

var<workgroup> scan_shared: array<u32, WG>;
var<workgroup> rebuild_due: u32;

fn cell_hash(c: vec2<i32>) -> u32 {
    let h = (u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u);
    return h & (simu[5] - 1u);
}

fn cell_of(p: vec2<real>) -> vec2<i32> {
    let cell = sim[8];
    return vec2<i32>(i32(floor(p.x / cell)), i32(floor(p.y / cell)));
}

fn rebuilding() -> bool { return atomicLoad(&flags[0]) != 0u; }

// The indirect arguments of the rebuild's dispatches (group 1, bound only for `plan_rebuild`,
// since a buffer may not be storage and indirect in one dispatch): NPLAN triples (x, 1, 1), then
// the NPLAN full workgroup counts the host wrote at upload.
@group(1) @binding(0) var<storage, read_write> rebuild_args: array<u32>;
const NPLAN: u32 = 4u;

@compute @workgroup_size(1)
fn plan_rebuild() {
    let due = rebuilding();
    for (var k = 0u; k < NPLAN; k++) {
        rebuild_args[3u * k] = select(0u, rebuild_args[3u * NPLAN + k], due);
    }
}

// Insertion sort of the first n entries (rows are short).
fn sort_row(row: ptr<function, array<u32, MAXN>>, n: u32) {
    for (var a = 1u; a < n; a++) {
        let key = (*row)[a];
        var b = a;
        while (b > 0u && (*row)[b - 1u] > key) { (*row)[b] = (*row)[b - 1u]; b--; }
        (*row)[b] = key;
    }
}

@compute @workgroup_size(WG)
fn grid_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let i = gid.x;
    if (i < simu[5]) { atomicStore(&cell_count[i], 0u); }
}

@compute @workgroup_size(WG)
fn grid_bin(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let i = gid.x;
    if (i >= simu[0]) { return; }
    let h = cell_hash(cell_of(peb_pos(i)));
    pebu[i * PU + 7u] = h;
    atomicAdd(&cell_count[h], 1u);
}

// Exclusive scan of the cell counts, 4 cells per thread, one block of 4 WG cells per
// workgroup; block totals to scan_blocks.
@compute @workgroup_size(WG)
fn scan_local(@builtin(local_invocation_id) lid: vec3<u32>,
              @builtin(workgroup_id) wid: vec3<u32>) {
    if (lid.x == 0u) { rebuild_due = atomicLoad(&flags[0]); }
    if (workgroupUniformLoad(&rebuild_due) == 0u) { return; }
    let cells = simu[5];
    let first = (wid.x * WG + lid.x) * 4u;
    var v: array<u32, 4>;
    var sum = 0u;
    for (var k = 0u; k < 4u; k++) {
        let c = first + k;
        v[k] = select(0u, atomicLoad(&cell_count[c]), c < cells);
        sum += v[k];
    }
    scan_shared[lid.x] = sum;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the thread sums.
    for (var off = 1u; off < WG; off *= 2u) {
        var add = 0u;
        if (lid.x >= off) { add = scan_shared[lid.x - off]; }
        workgroupBarrier();
        scan_shared[lid.x] += add;
        workgroupBarrier();
    }
    var running = scan_shared[lid.x] - sum;
    for (var k = 0u; k < 4u; k++) {
        let c = first + k;
        if (c < cells) { cell_start[c] = running; }
        running += v[k];
    }
    if (lid.x == WG - 1u) { scan_blocks[wid.x] = scan_shared[lid.x]; }
}

// Exclusive scan of the block totals in one workgroup.
@compute @workgroup_size(WG)
fn scan_top(@builtin(local_invocation_id) lid: vec3<u32>) {
    if (lid.x == 0u) { rebuild_due = atomicLoad(&flags[0]); }
    if (workgroupUniformLoad(&rebuild_due) == 0u) { return; }
    let blocks = simu[11];
    let per = (blocks + WG - 1u) / WG;
    let first = lid.x * per;
    var sum = 0u;
    for (var k = 0u; k < per; k++) {
        if (first + k < blocks) { sum += scan_blocks[first + k]; }
    }
    scan_shared[lid.x] = sum;
    workgroupBarrier();
    for (var off = 1u; off < WG; off *= 2u) {
        var add = 0u;
        if (lid.x >= off) { add = scan_shared[lid.x - off]; }
        workgroupBarrier();
        scan_shared[lid.x] += add;
        workgroupBarrier();
    }
    var running = scan_shared[lid.x] - sum;
    for (var k = 0u; k < per; k++) {
        let b = first + k;
        if (b < blocks) {
            let t = scan_blocks[b];
            scan_blocks[b] = running;
            running += t;
        }
    }
}

@compute @workgroup_size(WG)
fn scan_add(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let c = gid.x;
    let cells = simu[5];
    if (c < cells) {
        cell_start[c] += scan_blocks[c / (4u * WG)];
        atomicStore(&cell_count[c], 0u);
    }
    if (c == 0u) { cell_start[cells] = simu[0]; }
}

@compute @workgroup_size(WG)
fn grid_scatter(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let i = gid.x;
    if (i >= simu[0]) { return; }
    let h = pebu[i * PU + 7u];
    cell_sorted[cell_start[h] + atomicAdd(&cell_count[h], 1u)] = i;
}

// Pebble i's new pair row (partners j > i of other bodies within reach, ascending, duplicates
// from hash collisions removed) and wall row (elements within r + skin), with the history of
// the old rows matched by key.
@compute @workgroup_size(WG)
fn build_rows(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let i = gid.x;
    if (i >= simu[0]) { return; }
    let p = peb_pos(i);
    let ri = peb[i * PS + 5u];
    let body = pebu[i * PU + 1u];
    let skin = sim[7];
    let c = cell_of(p);
    var row: array<u32, MAXN>;
    var n = 0u;
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let h = cell_hash(c + vec2<i32>(dx, dy));
            for (var s = cell_start[h]; s < cell_start[h + 1u]; s++) {
                let j = cell_sorted[s];
                if (j <= i || pebu[j * PU + 1u] == body) { continue; }
                let reach = ri + peb[j * PS + 5u] + skin;
                let d = peb_pos(j) - p;
                if (dot(d, d) < reach * reach) {
                    if (n < MAXN) { row[n] = j; n++; } else { atomicStore(&flags[1], 1u); }
                }
            }
        }
    }
    // Insertion sort, then drop duplicates.
    sort_row(&row, n);
    var m = 0u;
    for (var a = 0u; a < n; a++) {
        if (m == 0u || row[m - 1u] != row[a]) { row[m] = row[a]; m++; }
    }
    let old_count = pebu[i * PU + 2u];
    var o = 0u;
    for (var a = 0u; a < m; a++) {
        let slot = i * MAXN + a;
        new_pair_other[slot] = row[a];
        for (var q = 0u; q < SR; q++) { new_pair[slot * SR + q] = 0.0; }
        while (o < old_count && pair_other[i * MAXN + o] < row[a]) { o++; }
        if (o < old_count && pair_other[i * MAXN + o] == row[a]) {
            let src = (i * MAXN + o) * SR;
            new_pair[slot * SR] = pair[src];
            new_pair[slot * SR + 1u] = pair[src + 1u];
            new_pair[slot * SR + 5u] = pair[src + 5u];
            new_pair[slot * SR + 6u] = pair[src + 6u];
            new_pair[slot * SR + 7u] = pair[src + 7u];
        }
    }
    pebu[i * PU + 5u] = m;

    let old_walls = pebu[i * PU + 3u];
    var w = 0u;
    o = 0u;
    for (var e = 0u; e < simu[2]; e++) {
        if (!(element_distance(e, p) < ri + skin)) { continue; }
        if (w >= MAXW) { atomicStore(&flags[2], 1u); break; }
        let slot = i * MAXW + w;
        new_wall_elem[slot] = e;
        for (var q = 0u; q < WR; q++) { new_wall[slot * WR + q] = 0.0; }
        while (o < old_walls && wall_elem[i * MAXW + o] < e) { o++; }
        if (o < old_walls && wall_elem[i * MAXW + o] == e) {
            let src = (i * MAXW + o) * WR;
            for (var q = 0u; q < 2u; q++) { new_wall[slot * WR + q] = wall[src + q]; }
            for (var q = 7u; q < 12u; q++) { new_wall[slot * WR + q] = wall[src + q]; }
        }
        w++;
    }
    pebu[i * PU + 6u] = w;
}

@compute @workgroup_size(WG)
fn commit_rows(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let i = gid.x;
    if (i >= simu[0]) { return; }
    let m = pebu[i * PU + 5u];
    for (var a = 0u; a < m; a++) {
        let slot = i * MAXN + a;
        pair_other[slot] = new_pair_other[slot];
        for (var q = 0u; q < SR; q++) { pair[slot * SR + q] = new_pair[slot * SR + q]; }
    }
    pebu[i * PU + 2u] = m;
    let w = pebu[i * PU + 6u];
    for (var a = 0u; a < w; a++) {
        let slot = i * MAXW + a;
        wall_elem[slot] = new_wall_elem[slot];
        for (var q = 0u; q < WR; q++) { wall[slot * WR + q] = new_wall[slot * WR + q]; }
    }
    pebu[i * PU + 3u] = w;
    peb[i * PS + 11u] = peb[i * PS];
    peb[i * PS + 12u] = peb[i * PS + 1u];
}

// Pebble j's lower incidence: the slots (i, j) of the rows of pebbles i < j, ascending in i,
// found from the grid with the same reach test as build_rows (same operands, same result).
@compute @workgroup_size(WG)
fn build_lower(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (!rebuilding()) { return; }
    let j = gid.x;
    if (j >= simu[0]) { return; }
    let pj = peb_pos(j);
    let rj = peb[j * PS + 5u];
    let body = pebu[j * PU + 1u];
    let skin = sim[7];
    let c = cell_of(pj);
    var row: array<u32, MAXN>;
    var n = 0u;
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let h = cell_hash(c + vec2<i32>(dx, dy));
            for (var s = cell_start[h]; s < cell_start[h + 1u]; s++) {
                let i = cell_sorted[s];
                if (i >= j || pebu[i * PU + 1u] == body) { continue; }
                let reach = peb[i * PS + 5u] + rj + skin;
                let d = pj - peb_pos(i);
                if (!(dot(d, d) < reach * reach)) { continue; }
                let count = pebu[i * PU + 2u];
                for (var k = 0u; k < count; k++) {
                    if (pair_other[i * MAXN + k] == j) {
                        let slot = i * MAXN + k;
                        var dup = false;
                        for (var q = 0u; q < n; q++) { if (row[q] == slot) { dup = true; } }
                        if (!dup) {
                            if (n < MAXN) { row[n] = slot; n++; } else { atomicStore(&flags[3], 1u); }
                        }
                        break;
                    }
                }
            }
        }
    }
    sort_row(&row, n);
    for (var a = 0u; a < n; a++) { lower[j * MAXN + a] = row[a]; }
    pebu[j * PU + 4u] = n;
}

@compute @workgroup_size(1)
fn finish_rebuild() {
    if (!rebuilding()) { return; }
    atomicStore(&flags[0], 0u);
    simu[10] += 1u;
    for (var b = 0u; b < simu[3]; b++) {
        wbody[b * WS + 20u] = wbody[b * WS];
        wbody[b * WS + 21u] = wbody[b * WS + 1u];
        wbody[b * WS + 22u] = wbody[b * WS + 2u];
    }
}
