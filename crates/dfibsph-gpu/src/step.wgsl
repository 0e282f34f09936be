// The GPU backend's kernels: one invocation per particle (or per cell), f64 throughout.
// Each kernel follows the function of `equations`, `integrate`, `body` or `boundary`
// named in its comment, term by term; the CPU function is the reference and the tests
// in `gpu::tests` hold each kernel against it.
//
// The host prepends (`gpu::layout::header`): the indices of the scalar parameters in
// `fp` (f64) and `ip` (u32), the scheme options as constants (CORRECTION_MODE,
// NO_SLIP) and the workgroup size WG.

// ---- bindings (one layout for every kernel) ----
@group(0) @binding(0) var<storage, read> fp: array<f64>;
@group(0) @binding(1) var<storage, read> ip: array<u32>;
// per body, BODY_STRIDE f64: centre(2) velocity(2) acceleration(2) radius, pad,
// u_s(2) dx_s(2)
@group(0) @binding(2) var<storage, read> bodies: array<f64>;
// x, y, vx, vy
@group(0) @binding(3) var<storage, read_write> xv: array<vec4<f64>>;
// rho, p, mass, eta
@group(0) @binding(4) var<storage, read_write> rpm: array<vec4<f64>>;
// id, kind, owner, cell
@group(0) @binding(5) var<storage, read_write> tags: array<vec4<u32>>;
@group(0) @binding(6) var<storage, read_write> start_xv: array<vec4<f64>>;
@group(0) @binding(7) var<storage, read_write> start_rho: array<f64>;
// ax, ay, drho, 0: level n-1, level n, predicted state, new state
@group(0) @binding(8) var<storage, read_write> rate_prev: array<vec4<f64>>;
@group(0) @binding(9) var<storage, read_write> rate_n: array<vec4<f64>>;
@group(0) @binding(10) var<storage, read_write> rate_star: array<vec4<f64>>;
@group(0) @binding(11) var<storage, read_write> rate_new: array<vec4<f64>>;

struct NearBody {
    distance: f64,
    curvature: f64,
    normal: vec2<f64>,
    velocity: vec2<f64>,
    acceleration: vec2<f64>,
}
@group(0) @binding(12) var<storage, read_write> near: array<NearBody>;

struct Correction {
    // columns (x_axis, y_axis) of L_i and of L_rho
    l: vec4<f64>,
    l_rho: vec4<f64>,
    g: vec2<f64>,
    p_rho2: f64,
    pad: f64,
}
@group(0) @binding(13) var<storage, read_write> corr: array<Correction>;
// grad rho (2), wall curvature b_i (2)
@group(0) @binding(14) var<storage, read_write> aux: array<vec4<f64>>;
@group(0) @binding(15) var<storage, read_write> mu: array<f64>;
@group(0) @binding(16) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(17) var<storage, read_write> cell_start: array<u32>;
@group(0) @binding(18) var<storage, read_write> sorted: array<u32>;
@group(0) @binding(19) var<storage, read_write> block_sums: array<u32>;
// per particle: -m f (2), m eta, 1 for a forced particle (Eq. 11)
@group(0) @binding(20) var<storage, read_write> contrib: array<vec4<f64>>;
@group(0) @binding(21) var<storage, read_write> partials: array<vec4<f64>>;
@group(0) @binding(22) var<storage, read_write> results: array<vec4<f64>>;
@group(0) @binding(23) var<storage, read_write> counters: array<atomic<u32>>;

const FLUID: u32 = 0u;
const WALL: u32 = 1u;
const BODY: u32 = 2u;
// a particle removed from the domain keeps its slot with this kind
const GONE: u32 = 3u;
const NO_BODY: u32 = 0xffffffffu;
const F64_MAX: f64 = 1.7976931348623157e308lf;
const R2_EPS: f64 = 1e-4lf;

fn n_particles() -> u32 { return ip[I_N]; }
fn moves(kind: u32) -> bool { return kind == FLUID || kind == BODY; }
fn finite(v: f64) -> bool { return abs(v) <= F64_MAX; }

// equations::wrap_axis / minimum_image
fn wrap_axis(v: f64, l: f64) -> f64 {
    if (l > 0.0lf) {
        if (v > 0.5lf * l) { return v - l; }
        if (v < -0.5lf * l) { return v + l; }
    }
    return v;
}
fn minimum_image(d: vec2<f64>) -> vec2<f64> {
    return vec2<f64>(wrap_axis(d.x, fp[F_PERIOD_X]), wrap_axis(d.y, fp[F_PERIOD_Y]));
}

// eos::EquationOfState::pressure
fn pressure(rho: f64) -> f64 {
    let c0 = fp[F_C0];
    return c0 * c0 * (rho - 1.0lf) + fp[F_BACKGROUND];
}

// kernel::Wendland::dwdr_over_r_within, for r < 2h
fn dwdr_over_r(r: f64) -> f64 {
    let inv_h = fp[F_INV_H];
    let s = 1.0lf - 0.5lf * (r * inv_h);
    return (-5.0lf * fp[F_NORM] * inv_h * inv_h) * s * s * s;
}

fn mat_vec(m: vec4<f64>, v: vec2<f64>) -> vec2<f64> {
    return vec2<f64>(m.x * v.x + m.z * v.y, m.y * v.x + m.w * v.y);
}

// ---- cell list (neighbours::CellGrid) ----
fn cell_axis(v0: f64, origin: f64, cell: f64, n: u32, per: f64) -> u32 {
    var v = v0;
    if (per > 0.0lf) { v = v - per * floor(v / per); }
    let c = max((v - origin) / cell, 0.0lf);
    // a non-finite position falls into the last cell (the check stops the run)
    if (!(c < f64(n - 1u))) { return n - 1u; }
    return u32(c);
}
fn cell_xy(x: vec2<f64>) -> vec2<u32> {
    return vec2<u32>(
        cell_axis(x.x, fp[F_ORIGIN_X], fp[F_CELL_X], ip[I_NX], fp[F_PERIOD_X]),
        cell_axis(x.y, fp[F_ORIGIN_Y], fp[F_CELL_Y], ip[I_NY], fp[F_PERIOD_Y]));
}
// CellGrid::adjacent: the k-th (k < 3) neighbouring cell index along an axis, or n
// when there is none
fn adjacent(c: u32, n: u32, periodic: bool, k: u32) -> u32 {
    if (periodic) { return (c + n - 1u + k) % n; }
    let a = i32(c) + i32(k) - 1;
    if (a < 0 || a >= i32(n)) { return n; }
    return u32(a);
}
// [start, end) in `sorted` of the k-th (k < 9) cell around cell `c`
fn cell_range(c: vec2<u32>, k: u32) -> vec2<u32> {
    let nx = ip[I_NX];
    let ny = ip[I_NY];
    let cy = adjacent(c.y, ny, fp[F_PERIOD_Y] > 0.0lf, k / 3u);
    let cx = adjacent(c.x, nx, fp[F_PERIOD_X] > 0.0lf, k % 3u);
    if (cx >= nx || cy >= ny) { return vec2<u32>(0u, 0u); }
    let ci = cy * nx + cx;
    return vec2<u32>(cell_start[ci], cell_start[ci + 1u]);
}

@compute @workgroup_size(WG)
fn bin_count(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    var m = tags[i];
    if (m.y == GONE) {
        m.w = NO_BODY;
    } else {
        let c = cell_xy(xv[i].xy);
        m.w = c.y * ip[I_NX] + c.x;
        atomicAdd(&cell_count[m.w], 1u);
    }
    tags[i] = m;
}

var<workgroup> scan_tmp: array<u32, WG>;

// exclusive scan of the counts within blocks of WG cells; block totals to block_sums
@compute @workgroup_size(WG)
fn scan_blocks(@builtin(global_invocation_id) g: vec3<u32>,
               @builtin(local_invocation_id) l: vec3<u32>,
               @builtin(workgroup_id) w: vec3<u32>) {
    let c = g.x;
    let n = ip[I_N_CELLS];
    var v = 0u;
    if (c < n) { v = atomicLoad(&cell_count[c]); }
    scan_tmp[l.x] = v;
    workgroupBarrier();
    // Hillis-Steele inclusive scan
    for (var off = 1u; off < WG; off = off * 2u) {
        var t = 0u;
        if (l.x >= off) { t = scan_tmp[l.x - off]; }
        workgroupBarrier();
        scan_tmp[l.x] = scan_tmp[l.x] + t;
        workgroupBarrier();
    }
    if (c < n) { cell_start[c] = scan_tmp[l.x] - v; }
    if (l.x == WG - 1u) { block_sums[w.x] = scan_tmp[l.x]; }
}

// exclusive scan of the block totals, by one invocation
@compute @workgroup_size(1)
fn scan_top() {
    let blocks = (ip[I_N_CELLS] + WG - 1u) / WG;
    var total = 0u;
    for (var b = 0u; b < blocks; b++) {
        let t = block_sums[b];
        block_sums[b] = total;
        total += t;
    }
    cell_start[ip[I_N_CELLS]] = total;
}

@compute @workgroup_size(WG)
fn scan_add(@builtin(global_invocation_id) g: vec3<u32>, @builtin(workgroup_id) w: vec3<u32>) {
    let c = g.x;
    if (c >= ip[I_N_CELLS]) { return; }
    cell_start[c] = cell_start[c] + block_sums[w.x];
    atomicStore(&cell_count[c], 0u);
}

@compute @workgroup_size(WG)
fn bin_scatter(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let c = tags[i].w;
    if (c == NO_BODY) { return; }
    sorted[cell_start[c] + atomicAdd(&cell_count[c], 1u)] = i;
}

// each cell's particles in slot (= id) order, so that every sum over neighbours runs
// in an order fixed by the state alone
@compute @workgroup_size(WG)
fn bin_sort(@builtin(global_invocation_id) g: vec3<u32>) {
    let c = g.x;
    if (c >= ip[I_N_CELLS]) { return; }
    let a = cell_start[c];
    let b = cell_start[c + 1u];
    for (var s = a + 1u; s < b; s++) {
        let v = sorted[s];
        var t = s;
        while (t > a && sorted[t - 1u] > v) {
            sorted[t] = sorted[t - 1u];
            t -= 1u;
        }
        sorted[t] = v;
    }
}

// ---- integrate::predict (Eqs. 14-17), keeping the start of the step ----
@compute @workgroup_size(WG)
fn predict(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let kind = tags[i].y;
    if (kind == GONE) { return; }
    let dt = fp[F_DT];
    var s = xv[i];
    var q = rpm[i];
    start_xv[i] = s;
    start_rho[i] = q.x;
    let r = rate_n[i];
    let r1 = rate_prev[i];
    q.x = q.x + 0.5lf * dt * (3.0lf * r.z - r1.z);
    q.y = pressure(q.x);
    rpm[i] = q;
    if (!moves(kind)) { return; }
    let a = r.xy;
    let a1 = r1.xy;
    let x = s.xy + (dt * s.zw + dt * dt / 6.0lf * (4.0lf * a - a1)) * (1.0lf - q.w);
    let v = s.zw + 0.5lf * dt * (3.0lf * a - a1);
    xv[i] = vec4<f64>(x, v);
}

fn body_at(b: u32, k: u32) -> vec2<f64> {
    return vec2<f64>(bodies[b * BODY_STRIDE + k], bodies[b * BODY_STRIDE + k + 1u]);
}

// body::forcing::impose_body_velocity and move_with_bodies (PredictorBody)
@compute @workgroup_size(WG)
fn predict_bodies(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let b = tags[i].z;
    if (b == NO_BODY || tags[i].y == GONE) { return; }
    let eta = rpm[i].w;
    var s = xv[i];
    if (ip[I_IMPOSE_VELOCITY] != 0u) {
        s = vec4<f64>(s.xy, eta * body_at(b, B_U_NEW) + (1.0lf - eta) * s.zw);
    }
    if (ip[I_MOVE_RIGIDLY] != 0u) {
        s = vec4<f64>(s.xy + body_at(b, B_DX) * eta, s.zw);
    }
    xv[i] = s;
}

// ---- body::near_bodies (circles: shape::Outline::Circle) ----
@compute @workgroup_size(WG)
fn near_bodies(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    var nb: NearBody;
    nb.distance = F64_MAX;
    nb.curvature = 0.0lf;
    nb.normal = vec2<f64>(1.0lf, 0.0lf);
    nb.velocity = vec2<f64>(0.0lf);
    nb.acceleration = vec2<f64>(0.0lf);
    if (moves(tags[i].y)) {
        let x = xv[i].xy;
        for (var b = 0u; b < ip[I_N_BODIES]; b++) {
            let local = minimum_image(x - body_at(b, B_CENTRE));
            let radius = bodies[b * BODY_STRIDE + B_RADIUS];
            let len = sqrt(dot(local, local));
            let d = len - radius;
            if (d < nb.distance) {
                nb.distance = d;
                // the centre has no nearest outline point; any direction will do there
                if (len > 0.0lf && finite(len)) {
                    nb.normal = local / len;
                } else {
                    nb.normal = vec2<f64>(1.0lf, 0.0lf);
                }
                nb.curvature = 1.0lf / radius;
                nb.velocity = body_at(b, B_VELOCITY);
                nb.acceleration = body_at(b, B_ACCELERATION);
            }
        }
    }
    near[i] = nb;
}

// ---- sweep 1: correction::moment_matrix and correction_of (Eq. 8), p/rho^2 ----
fn min_eigenvalue_sym(a: vec4<f64>) -> f64 {
    let p = a.x;
    let q = a.w;
    let s = 0.5lf * (a.z + a.y);
    let mean = 0.5lf * (p + q);
    return mean - sqrt(0.25lf * (p - q) * (p - q) + s * s);
}
fn inverse2(a: vec4<f64>) -> vec4<f64> {
    let inv_det = 1.0lf / (a.x * a.w - a.z * a.y);
    return vec4<f64>(a.w * inv_det, -a.y * inv_det, -a.z * inv_det, a.x * inv_det);
}
// correction_from_moment: (L, corrected)
fn correction_from_moment(a: vec4<f64>, min_eigenvalue: f64) -> vec4<f64> {
    let lam = min_eigenvalue_sym(a);
    if (finite(lam) && lam >= min_eigenvalue) { return inverse2(a); }
    return vec4<f64>(1.0lf, 0.0lf, 0.0lf, 1.0lf);
}
fn is_identity(m: vec4<f64>) -> bool {
    return m.x == 1.0lf && m.y == 0.0lf && m.z == 0.0lf && m.w == 1.0lf;
}

@compute @workgroup_size(WG)
fn sweep_moments(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let kind = tags[i].y;
    if (kind == GONE) { return; }
    let xi = xv[i].xy;
    let support2 = fp[F_SUPPORT2];
    var a = vec4<f64>(0.0lf);
    var gs = vec2<f64>(0.0lf);
    var touches = kind == BODY;
    let c = cell_xy(xi);
    for (var k = 0u; k < 9u; k++) {
        let range = cell_range(c, k);
        for (var s = range.x; s < range.y; s++) {
            let j = sorted[s];
            let x_ij = minimum_image(xv[j].xy - xi);
            let r2 = dot(x_ij, x_ij);
            if (j == i || r2 >= support2) { continue; }
            let qj = rpm[j];
            let gw = -dwdr_over_r(sqrt(r2)) * x_ij * (qj.z / qj.x);
            a += vec4<f64>(gw * x_ij.x, gw * x_ij.y);
            gs += gw;
            touches = touches || tags[j].y == BODY;
        }
    }
    var applies = true;
    if (CORRECTION_MODE == MODE_OUTSIDE_BODIES) { applies = kind != BODY; }
    if (CORRECTION_MODE == MODE_AWAY_FROM_BODIES) { applies = !touches; }
    if (CORRECTION_MODE == MODE_NONE) { applies = false; }
    var l = vec4<f64>(1.0lf, 0.0lf, 0.0lf, 1.0lf);
    var corrected = false;
    if (applies) {
        let lam = min_eigenvalue_sym(a);
        if (finite(lam) && lam >= fp[F_MIN_EIGENVALUE]) {
            l = inverse2(a);
            corrected = true;
        }
    }
    var l_rho = l;
    if (!corrected) { l_rho = correction_from_moment(a, RENORMALISATION_MIN_EIGENVALUE); }
    let q = rpm[i];
    corr[i] = Correction(l, l_rho, gs, q.y / (q.x * q.x), 0.0lf);
}

// ---- sweep 2: density_gradient_at (Eq. 6) and, with the quadratic no-slip, the wall
// curvature (scheme::wall_curvature_pass, momentum::wall_curvature) ----
@compute @workgroup_size(WG)
fn sweep_gradients(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let kind = tags[i].y;
    if (kind == GONE) { return; }
    let xi = xv[i].xy;
    let qi = rpm[i];
    let ci = corr[i];
    let support2 = fp[F_SUPPORT2];
    let nb = near[i];
    let curvature = NO_SLIP == NO_SLIP_QUADRATIC && kind == FLUID
        && nb.distance < fp[F_SUPPORT];
    var s = vec2<f64>(0.0lf);
    var a_np = vec2<f64>(fp[F_GRAVITY_X], fp[F_GRAVITY_Y]);
    let c = cell_xy(xi);
    for (var k = 0u; k < 9u; k++) {
        let range = cell_range(c, k);
        for (var t = range.x; t < range.y; t++) {
            let j = sorted[t];
            let x_ij = minimum_image(xv[j].xy - xi);
            let r2 = dot(x_ij, x_ij);
            if (j == i || r2 >= support2) { continue; }
            let qj = rpm[j];
            let gw = -dwdr_over_r(sqrt(r2)) * x_ij;
            s += gw * ((qj.x - qi.x) * (qj.z / qj.x));
            if (curvature) {
                // momentum::pressure_term
                a_np += mat_vec(ci.l, gw) * (-qj.z * (ci.p_rho2 + corr[j].p_rho2));
            }
        }
    }
    var b = vec2<f64>(0.0lf);
    if (curvature) {
        // a particle almost on the outline would make the shear estimate unbounded
        let d = max(nb.distance, 0.25lf * fp[F_H]);
        let w = xv[i].zw - nb.velocity;
        let tangent = vec2<f64>(-nb.normal.y, nb.normal.x);
        let shear = dot(w, tangent) / d;
        b = 0.5lf * tangent * (dot(nb.acceleration - a_np, tangent) / fp[F_NU] - nb.curvature * shear);
    }
    aux[i] = vec4<f64>(mat_vec(ci.l_rho, s), b);
}

// momentum::no_slip_factor
fn no_slip_factor(d_fluid: f64, depth_body: f64, max_factor: f64) -> f64 {
    let depth = max(depth_body, 0.0lf);
    if (d_fluid * max_factor <= d_fluid + depth) { return max_factor; }
    return 1.0lf + depth / d_fluid;
}

// ---- sweep 3: scheme::rates_at: continuity (Eqs. 5-6), momentum (Eq. 7) and the
// Monaghan-Kos factor ----
@compute @workgroup_size(WG)
fn sweep_rates(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let kind = tags[i].y;
    if (kind == GONE) { return; }
    let si = xv[i];
    let xi = si.xy;
    let ui = si.zw;
    let qi = rpm[i];
    let rho_i = qi.x;
    let ci = corr[i];
    let l = ci.l;
    let support2 = fp[F_SUPPORT2];
    let h = fp[F_H];
    let c = cell_xy(xi);
    var acc = vec2<f64>(0.0lf);
    var drho = 0.0lf;
    var mu_max = 0.0lf;
    let delta_h_c0 = fp[F_DELTA] * h * fp[F_C0];
    let two_nu = 2.0lf * fp[F_NU];
    let g_i = ci.g;
    let grad_rho_i = aux[i].xy;
    let eps2 = R2_EPS * h * h;
    let mk_eps2 = 0.01lf * h * h;
    let max_factor = fp[F_NO_SLIP_MAX_FACTOR];
    for (var k = 0u; k < 9u; k++) {
        let range = cell_range(c, k);
        for (var t = range.x; t < range.y; t++) {
            let j = sorted[t];
            let x_ij = minimum_image(xv[j].xy - xi);
            let r2 = dot(x_ij, x_ij);
            if (j == i || r2 >= support2) { continue; }
            let qj = rpm[j];
            let gw = mat_vec(l, -dwdr_over_r(sqrt(r2)) * x_ij);
            let rho_j = qj.x;
            let v_j = qj.z / rho_j;
            let u_ji = xv[j].zw - ui;
            // continuity::divergence_term
            drho += -rho_i * dot(u_ji, gw) * v_j;
            if (kind == WALL) { continue; }
            let x_over_r2 = x_ij / (r2 + eps2);
            let kind_j = tags[j].y;
            if (kind_j != WALL) {
                // continuity::psi and diffusion_term
                let psi = x_over_r2 * (2.0lf * (rho_j - rho_i)) - (grad_rho_i + aux[j].xy);
                drho += delta_h_c0 * dot(psi, gw) * v_j;
            }
            // momentum::pressure_term
            acc += gw * (-qj.z * (ci.p_rho2 + corr[j].p_rho2));
            // scheme::viscous_continuation: the factor beta and the curvature term
            var beta = 1.0lf;
            var extra = vec2<f64>(0.0lf);
            if (NO_SLIP != NO_SLIP_PLAIN) {
                var fluid = NO_BODY;
                var body = NO_BODY;
                var side = 1.0lf;
                if (kind == FLUID && kind_j == BODY) { fluid = i; body = j; }
                if (kind == BODY && kind_j == FLUID) { fluid = j; body = i; side = -1.0lf; }
                if (fluid != NO_BODY) {
                    let d_f = near[fluid].distance;
                    let depth = -near[body].distance;
                    beta = no_slip_factor(d_f, depth, max_factor);
                    if (NO_SLIP == NO_SLIP_QUADRATIC) {
                        // momentum::curvature_continuation
                        let dp = max(depth, 0.0lf);
                        extra = side * (aux[fluid].zw * (dp * (d_f + dp)));
                    }
                }
            }
            // momentum::viscous_term
            let visc = two_nu * dot(x_over_r2 - g_i, gw) * v_j;
            if (NO_SLIP == NO_SLIP_QUADRATIC) {
                acc += (u_ji * beta + extra) * visc;
            } else {
                acc += u_ji * visc * beta;
            }
            mu_max = max(mu_max, abs(h * dot(u_ji, x_ij) / (r2 + mk_eps2)));
        }
    }
    if (kind != WALL) { acc += vec2<f64>(fp[F_GRAVITY_X], fp[F_GRAVITY_Y]); }
    let rate = vec4<f64>(acc, drho, 0.0lf);
    if (ip[I_STAGE] == STAGE_NEW) {
        rate_new[i] = rate;
    } else {
        rate_star[i] = rate;
    }
    mu[i] = mu_max;
}

// ---- integrate::correct (Eqs. 18-21) ----
@compute @workgroup_size(WG)
fn correct(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let kind = tags[i].y;
    if (kind == GONE) { return; }
    let dt = fp[F_DT];
    let s = start_xv[i];
    let star = rate_star[i];
    let r = rate_n[i];
    let r1 = rate_prev[i];
    var q = rpm[i];
    q.x = start_rho[i] + dt / 12.0lf * (5.0lf * star.z + 8.0lf * r.z - r1.z);
    q.y = pressure(q.x);
    rpm[i] = q;
    if (!moves(kind)) { return; }
    let x = s.xy + (dt * s.zw + dt * dt / 6.0lf * (star.xy + 2.0lf * r.xy)) * (1.0lf - q.w);
    let v = s.zw + dt / 12.0lf * (5.0lf * star.xy + 8.0lf * r.xy - r1.xy);
    xv[i] = vec4<f64>(x, v);
}

// ---- body::forcing::apply_virtual_force (Eqs. 22-24), each forced particle's share
// of the body force (Eq. 11) into `contrib` ----
@compute @workgroup_size(WG)
fn virtual_force(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let b = tags[i].z;
    if (b == NO_BODY || tags[i].y == GONE) {
        contrib[i] = vec4<f64>(0.0lf);
        return;
    }
    let dt = fp[F_DT];
    let eta = rpm[i].w;
    let m = rpm[i].z;
    var s = xv[i];
    let f = eta * (body_at(b, B_U_NEW) - s.zw) / dt;
    s = vec4<f64>(s.xy + body_at(b, B_DX) * eta, s.zw + dt * f);
    xv[i] = s;
    contrib[i] = vec4<f64>(-m * f, m * eta, 1.0lf);
}

var<workgroup> sum_tmp: array<vec4<f64>, WG>;

// sums of `contrib` over the forced particles of body `w.y`, per block of WG slots,
// as a tree in slot order
@compute @workgroup_size(WG)
fn sum_blocks(@builtin(global_invocation_id) g: vec3<u32>,
              @builtin(local_invocation_id) l: vec3<u32>,
              @builtin(workgroup_id) w: vec3<u32>) {
    let i = g.x;
    var v = vec4<f64>(0.0lf);
    if (i < n_particles() && tags[i].z == w.y && tags[i].y != GONE) { v = contrib[i]; }
    sum_tmp[l.x] = v;
    workgroupBarrier();
    for (var off = WG / 2u; off > 0u; off = off / 2u) {
        if (l.x < off) { sum_tmp[l.x] = sum_tmp[l.x] + sum_tmp[l.x + off]; }
        workgroupBarrier();
    }
    if (l.x == 0u) { partials[w.y * ip[I_N_BLOCKS] + w.x] = sum_tmp[0]; }
}

// the blocks' sums of each body in block order, into results[RESULT_FORCES + body]
@compute @workgroup_size(1)
fn sum_final() {
    let blocks = ip[I_N_BLOCKS];
    for (var b = 0u; b < ip[I_N_BODIES]; b++) {
        var t = vec4<f64>(0.0lf);
        for (var k = 0u; k < blocks; k++) { t += partials[b * blocks + k]; }
        results[RESULT_FORCES + b] = t;
    }
}

// ---- boundary::damping::apply_damping, host::remove_escaped ----
// damping::ramp: (exp(s^3.5) - 1) / (e - 1) = 1 - Gamma(s), with exp by its Taylor
// series (Vulkan has no f64 exp), exact to rounding on [-1, 1]
fn exp_unit(y: f64) -> f64 {
    var term = 1.0lf;
    var sum = 1.0lf;
    for (var k = 1; k < 22; k++) {
        term = term * y / f64(k);
        sum += term;
    }
    return sum;
}
// exp(-y) for y >= 0: halve y into [0, 1], then square back
fn exp_neg(y0: f64) -> f64 {
    var y = y0;
    var n = 0u;
    loop {
        if (y <= 1.0lf || n >= 64u) { break; }
        y = 0.5lf * y;
        n++;
    }
    var e = exp_unit(-y);
    for (var k = 0u; k < n; k++) { e = e * e; }
    return e;
}
fn ramp(s0: f64) -> f64 {
    let s = clamp(s0, 0.0lf, 1.0lf);
    let s35 = s * s * s * sqrt(s);
    return (exp_unit(s35) - 1.0lf) / (2.718281828459045lf - 1.0lf);
}
// damping::DampingLayer::factor: Gamma(s) per step, or exp(-r dt (1 - Gamma(s)))
fn layer_factor(s: f64, strength: f64) -> f64 {
    if (strength < 0.0lf) { return 1.0lf - ramp(s); }
    return exp_neg(strength * ramp(s));
}

@compute @workgroup_size(WG)
fn damp_and_remove(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    var m = tags[i];
    if (m.y == GONE) { return; }
    var s = xv[i];
    if (m.y == FLUID) {
        for (var k = 0u; k < ip[I_N_LAYERS]; k++) {
            let row = F_LAYERS + F_LAYER_SLOTS * k;
            let axis = u32(fp[row]);
            let inner = fp[row + 1u];
            let wall = fp[row + 2u];
            let sl = (s[axis] - inner) / (wall - inner);
            if (sl > 0.0lf) {
                let f = layer_factor(sl, fp[row + 3u]);
                s = vec4<f64>(s.xy, s.zw * f);
            }
        }
    }
    let px = fp[F_PERIOD_X];
    let py = fp[F_PERIOD_Y];
    if (px > 0.0lf) { s.x = s.x - px * floor(s.x / px); }
    if (py > 0.0lf) { s.y = s.y - py * floor(s.y / py); }
    xv[i] = s;
    let inside_x = px > 0.0lf || (s.x >= fp[F_LO_X] && s.x <= fp[F_HI_X]);
    let inside_y = py > 0.0lf || (s.y >= fp[F_LO_Y] && s.y <= fp[F_HI_Y]);
    let is_finite = finite(s.x) && finite(s.y);
    if (is_finite && !(inside_x && inside_y)) {
        atomicAdd(&counters[COUNTER_REMOVED + m.y], 1u);
        m.y = GONE;
        m.z = NO_BODY;
        tags[i] = m;
    }
}

// ---- body::forcing::assign_volume_of_solid and capture_inside_fluid ----
@compute @workgroup_size(WG)
fn volume_of_solid(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    var m = tags[i];
    if (m.y == GONE) { return; }
    var q = rpm[i];
    q.w = 0.0lf;
    m.z = NO_BODY;
    let selected = moves(m.y) && (ip[I_FORCING] == FORCING_VOLUME || m.y == BODY);
    if (selected) {
        let x = xv[i].xy;
        for (var b = 0u; b < ip[I_N_BODIES]; b++) {
            let local = x - body_at(b, B_CENTRE);
            let r = bodies[b * BODY_STRIDE + B_RADIUS];
            let l2 = dot(local, local);
            if (l2 > r * r * 1.0001lf) { continue; }
            // shape::Outline::volume_of_solid for a circle
            let rt = r * (1.0lf + 1e-9lf);
            if (l2 <= rt * rt) {
                q.w = 1.0lf;
                m.z = b;
                break;
            }
        }
    }
    if (ip[I_FORCING] == FORCING_VOLUME && m.y == FLUID && m.z != NO_BODY) {
        m.y = BODY;
        atomicAdd(&counters[COUNTER_CAPTURED], 1u);
    }
    rpm[i] = q;
    tags[i] = m;
}

// ---- reductions: the largest |a_i| of freely moving particles (level n) and the
// largest Monaghan-Kos factor of the last evaluation ----
var<workgroup> max_tmp: array<vec4<f64>, WG>;

@compute @workgroup_size(WG)
fn max_blocks(@builtin(global_invocation_id) g: vec3<u32>,
              @builtin(local_invocation_id) l: vec3<u32>,
              @builtin(workgroup_id) w: vec3<u32>) {
    let i = g.x;
    var v = vec4<f64>(0.0lf);
    if (i < n_particles()) {
        let kind = tags[i].y;
        if (kind != GONE) {
            v.y = mu[i];
            if (moves(kind) && rpm[i].w < 1.0lf) {
                let a = rate_n[i].xy;
                v.x = sqrt(dot(a, a));
            }
        }
    }
    max_tmp[l.x] = v;
    workgroupBarrier();
    for (var off = WG / 2u; off > 0u; off = off / 2u) {
        if (l.x < off) { max_tmp[l.x] = max(max_tmp[l.x], max_tmp[l.x + off]); }
        workgroupBarrier();
    }
    if (l.x == 0u) { partials[w.x] = max_tmp[0]; }
}

@compute @workgroup_size(1)
fn max_final() {
    var t = vec4<f64>(0.0lf);
    for (var k = 0u; k < ip[I_N_BLOCKS]; k++) { t = max(t, partials[k]); }
    results[RESULT_MAX] = t;
}

// ---- host::check: the lowest id whose state is not finite or out of the band ----
@compute @workgroup_size(WG)
fn check(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= n_particles()) { return; }
    let m = tags[i];
    if (m.y == GONE) { return; }
    let s = xv[i];
    let rho = rpm[i].x;
    let ok = finite(s.x) && finite(s.y) && finite(s.z) && finite(s.w) && finite(rho)
        && rho >= fp[F_BAND_LO] && rho <= fp[F_BAND_HI];
    if (!ok) { atomicMin(&counters[COUNTER_BAD], m.x); }
}
