//! The GPU backend: the whole step on the device, through wgpu (Vulkan, Metal, DX12)
//! and the WGSL compute kernels of `step.wgsl`, in f64 (`Features::SHADER_F64`).
//!
//! - The particle state stays on the device between outputs. Per step the host writes
//!   the time step and the bodies' kinematics (a few hundred bytes) and reads back
//!   the reductions it needs: the body forces, the maxima for the next time step, the
//!   removed and captured counts and the stability check (`TRAFFIC_PER_STEP`).
//! - Neighbours: a cell list rebuilt at every evaluation (counting sort with atomics,
//!   a scan, then each cell's particles sorted by slot). Particles keep their slots
//!   (slot order is id order), so every sum over neighbours runs in an order fixed by
//!   the state alone, and the same run on the same adapter gives the same bits. A
//!   particle that leaves the domain keeps its slot as `GONE`.
//! - Three sweeps per evaluation: the moments and corrections (Eq. 8), the density
//!   gradients (Eq. 6) with the wall curvature, and the rates (Eqs. 5-7).
//! - The scheme options (kernel correction, no-slip) are constants of the compiled
//!   kernels (`layout::header`).
//!
//! A program offers this backend to `dfibsph::backend::BackendKind::{Gpu, Auto}` by
//! calling `provide()` once at its start; the dfibsph binary does.

mod device;
pub mod layout;

pub use device::{probe, GpuError};
use device::{Buffers, Gpu};
use dfibsph::backend::profile::Profile;
use dfibsph::backend::{
    Backend, BadParticle, BodyKinematics, FastestParticle, Reductions, Setting, Stage,
};
use dfibsph::body::forcing::{BodyForce, Forcing, PredictorBody};
use dfibsph::boundary::damping::{DampingLayer, Strength};
use dfibsph::neighbours::CellGrid;
use dfibsph::particles::{Kind, Particles};
use glam::DVec2;
use layout::{body, f, i, WG};

/// The kind tag of a slot whose particle left the domain (`GONE` in `step.wgsl`).
pub const KIND_GONE: u32 = 3;

/// The GPU backend.
pub struct GpuBackend {
    gpu: Gpu,
    setting: Setting,
    grid: CellGrid,
    /// Device buffers for `capacity` slots (none before `reserve`).
    buffers: Option<Buffers>,
    capacity: usize,
    /// Slots in use (particles uploaded, including those removed since).
    slots: usize,
    /// Id of each slot, for the messages of `check`.
    ids: Vec<u32>,
    /// Particles of each kind (fluid, wall, body) still in the domain.
    counts: [usize; 3],
    fp: Vec<f64>,
    ip: Vec<u32>,
    rows: Vec<f64>,
    /// Bytes moved between host and device since the upload, and steps since.
    traffic: std::cell::Cell<(u64, u64)>,
}

impl GpuBackend {
    /// Open the first adapter with 64-bit floats in shaders, and compile the kernels
    /// for the setting's scheme options.
    pub fn open(setting: Setting) -> Result<Self, GpuError> {
        let s = &setting.scheme;
        let gpu = Gpu::open(s.correction_mode, s.body_no_slip)?;
        let grid = CellGrid::with_period(
            setting.domain.0,
            setting.domain.1,
            s.kernel.support(),
            setting.period,
        );
        let mut fp = vec![0.0; f::LEN];
        let k = s.kernel;
        fp[f::H] = k.h();
        fp[f::INV_H] = 1.0 / k.h();
        fp[f::NORM] = k.norm();
        fp[f::SUPPORT] = k.support();
        fp[f::SUPPORT2] = k.support() * k.support();
        fp[f::C0] = s.c0;
        fp[f::DELTA] = s.delta;
        fp[f::NU] = s.nu;
        fp[f::GRAVITY_X] = s.gravity.x;
        fp[f::GRAVITY_Y] = s.gravity.y;
        fp[f::MIN_EIGENVALUE] = s.correction_min_eigenvalue;
        fp[f::NO_SLIP_MAX_FACTOR] = s.no_slip_max_factor;
        fp[f::BACKGROUND] = setting.eos.background;
        fp[f::ORIGIN_X] = grid.origin.x;
        fp[f::ORIGIN_Y] = grid.origin.y;
        fp[f::CELL_X] = grid.cell.x;
        fp[f::CELL_Y] = grid.cell.y;
        fp[f::PERIOD_X] = setting.period.x;
        fp[f::PERIOD_Y] = setting.period.y;
        fp[f::LO_X] = setting.domain.0.x;
        fp[f::LO_Y] = setting.domain.0.y;
        fp[f::HI_X] = setting.domain.1.x;
        fp[f::HI_Y] = setting.domain.1.y;
        let mut ip = vec![0u32; i::LEN];
        ip[i::NX] = grid.nx as u32;
        ip[i::NY] = grid.ny as u32;
        ip[i::N_CELLS] = grid.n_cells() as u32;
        Ok(GpuBackend {
            gpu,
            setting,
            grid,
            buffers: None,
            capacity: 0,
            slots: 0,
            ids: Vec::new(),
            counts: [0; 3],
            fp,
            ip,
            rows: Vec::new(),
            traffic: std::cell::Cell::new((0, 0)),
        })
    }

    /// The adapter's name and API.
    pub fn adapter(&self) -> String {
        self.gpu.adapter_name()
    }

    fn buffers(&self) -> &Buffers {
        self.buffers
            .as_ref()
            .expect("the GPU backend has no state: upload one first")
    }

    fn blocks(&self) -> u32 {
        (self.slots as u32).div_ceil(WG)
    }

    fn count_traffic(&self, bytes: usize) {
        let (b, s) = self.traffic.get();
        self.traffic.set((b + bytes as u64, s));
    }

    /// The renormalised density gradient of every slot at the last evaluation (Eq. 6).
    pub fn density_gradients(&self) -> Vec<DVec2> {
        let aux: Vec<f64> = self.gpu.read(&self.buffers().aux, 0, 4 * self.slots);
        aux.chunks(4).map(|a| DVec2::new(a[0], a[1])).collect()
    }

    fn write_fp(&self, slots: std::ops::Range<usize>) {
        let b = self.buffers();
        let bytes: &[u8] = bytemuck::cast_slice(&self.fp[slots.clone()]);
        self.gpu
            .queue
            .write_buffer(&b.fp, (slots.start * 8) as u64, bytes);
        self.count_traffic(bytes.len());
    }

    fn write_ip(&self) {
        let bytes: &[u8] = bytemuck::cast_slice(&self.ip);
        self.gpu.queue.write_buffer(&self.buffers().ip, 0, bytes);
        self.count_traffic(bytes.len());
    }

    fn write_rows(&self) {
        if self.rows.is_empty() {
            return;
        }
        let bytes: &[u8] = bytemuck::cast_slice(&self.rows);
        self.gpu
            .queue
            .write_buffer(&self.buffers().bodies, 0, bytes);
        self.count_traffic(bytes.len());
    }

    fn set_kinematics(&mut self, bodies: &[BodyKinematics]) {
        for (b, k) in bodies.iter().enumerate() {
            let row = &mut self.rows[b * body::STRIDE..(b + 1) * body::STRIDE];
            row[body::CENTRE..body::CENTRE + 2].copy_from_slice(&k.centre.to_array());
            row[body::VELOCITY..body::VELOCITY + 2].copy_from_slice(&k.velocity.to_array());
            row[body::ACCELERATION..body::ACCELERATION + 2]
                .copy_from_slice(&k.acceleration.to_array());
            let dfibsph::backend::Outline::Circle { radius } = k.outline;
            row[body::RADIUS] = radius;
        }
        self.write_rows();
    }

    fn set_step_motion(&mut self, u: &[DVec2], dx: &[DVec2]) {
        for (b, (u, dx)) in u.iter().zip(dx).enumerate() {
            let row = &mut self.rows[b * body::STRIDE..(b + 1) * body::STRIDE];
            row[body::U_NEW..body::U_NEW + 2].copy_from_slice(&u.to_array());
            row[body::DX..body::DX + 2].copy_from_slice(&dx.to_array());
        }
        self.write_rows();
    }

    fn set_dt(&mut self, dt: f64) {
        self.fp[f::DT] = dt;
        self.write_fp(f::DT..f::DT + 1);
    }

    fn uses_near_body(&self) -> bool {
        self.setting.scheme.body_no_slip.factor_cap(1.0).is_some()
    }

    /// Run kernels over the slots, in order, in one submission.
    fn over_slots(&self, kernels: &[&str]) {
        let b = self.buffers();
        let n = self.blocks();
        self.gpu
            .submit(b, kernels.iter().map(|k| (*k, [n, 1, 1])).collect());
    }

    /// Allocate the device buffers for `n` particles.
    fn allocate(&mut self, n: usize) -> Result<(), GpuError> {
        if n <= self.capacity && self.buffers.is_some() {
            return Ok(());
        }
        let cells = self.grid.n_cells();
        let blocks = n.div_ceil(WG as usize);
        self.buffers = Some(self.gpu.allocate(n, cells, blocks)?);
        self.capacity = n;
        Ok(())
    }

    /// Rates of the state into the predicted or new slot.
    fn run_evaluation(&mut self, stage: Stage, bodies: &[BodyKinematics]) {
        self.set_kinematics(bodies);
        self.ip[i::STAGE] = match stage {
            Stage::Predicted => layout::STAGE_PREDICTED,
            Stage::New => layout::STAGE_NEW,
        };
        self.write_ip();
        let b = self.buffers();
        let n = self.blocks();
        let c = (self.grid.n_cells() as u32).div_ceil(WG);
        let mut k: Vec<(&str, [u32; 3])> = Vec::new();
        if self.uses_near_body() {
            k.push(("near_bodies", [n, 1, 1]));
        }
        k.extend([
            ("bin_count", [n, 1, 1]),
            ("scan_blocks", [c, 1, 1]),
            ("scan_top", [1, 1, 1]),
            ("scan_add", [c, 1, 1]),
            ("bin_scatter", [n, 1, 1]),
            ("bin_sort", [c, 1, 1]),
            ("sweep_moments", [n, 1, 1]),
            ("sweep_gradients", [n, 1, 1]),
            ("sweep_rates", [n, 1, 1]),
        ]);
        self.gpu.clear(&b.cell_count);
        self.gpu.submit(b, k);
    }
}

impl Backend for GpuBackend {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn reserve(&mut self, n: usize, bodies: usize) -> Result<(), String> {
        if bodies > device::MAX_BODIES {
            return Err(format!(
                "the gpu backend takes at most {} bodies, the case has {bodies}",
                device::MAX_BODIES
            ));
        }
        self.allocate(n).map_err(|e| e.to_string())
    }

    fn upload(&mut self, mut particles: Particles, bodies: &[BodyKinematics], start: bool) {
        let mut order: Vec<u32> = (0..particles.len() as u32).collect();
        order.sort_unstable_by_key(|&k| particles.id[k as usize]);
        particles.permute(&order);
        let n = particles.len();
        self.allocate(n)
            .unwrap_or_else(|e| panic!("{e} (the solver reserves before it uploads)"));
        self.slots = n;
        self.ids.clone_from(&particles.id);
        self.counts = [
            particles.count(Kind::Fluid),
            particles.count(Kind::Wall),
            particles.count(Kind::Body),
        ];
        self.rows = vec![0.0; body::STRIDE * bodies.len().max(1)];
        self.ip[i::N] = n as u32;
        self.ip[i::N_BODIES] = bodies.len() as u32;
        self.ip[i::N_BLOCKS] = self.blocks();
        self.traffic.set((0, 0));
        self.write_fp(0..f::LEN);
        self.write_ip();
        self.gpu.write_state(self.buffers(), &particles);
        self.run_evaluation(Stage::New, bodies);
        let b = self.buffers();
        if start {
            self.gpu.copy(&b.rate_new, &b.rate_n);
            self.gpu.copy(&b.rate_new, &b.rate_prev);
        }
        self.traffic.set((0, 0));
    }

    fn download(&self) -> Particles {
        let (mut p, raw) = self.gpu.read_state(self.buffers(), 0, self.slots);
        let keep: Vec<u32> = (0..p.len() as u32)
            .filter(|&k| raw[k as usize] != KIND_GONE)
            .collect();
        p.select(&keep);
        p
    }

    fn len(&self) -> usize {
        self.counts.iter().sum()
    }

    fn counts(&self) -> [usize; 3] {
        self.counts
    }

    fn predict(&mut self, dt: f64) {
        let (b, s) = self.traffic.get();
        self.traffic.set((b, s + 1));
        self.set_dt(dt);
        self.over_slots(&["predict"]);
    }

    fn predict_bodies(&mut self, mode: PredictorBody, u: &[DVec2], dx: &[DVec2]) {
        if !(mode.imposes_velocity() || mode.moves_rigidly()) || u.is_empty() {
            return;
        }
        self.set_step_motion(u, dx);
        self.ip[i::IMPOSE_VELOCITY] = mode.imposes_velocity() as u32;
        self.ip[i::MOVE_RIGIDLY] = mode.moves_rigidly() as u32;
        self.write_ip();
        self.over_slots(&["predict_bodies"]);
    }

    fn evaluate(&mut self, stage: Stage, bodies: &[BodyKinematics]) {
        self.run_evaluation(stage, bodies);
    }

    fn correct(&mut self, dt: f64) {
        self.set_dt(dt);
        self.over_slots(&["correct"]);
    }

    fn force_bodies(&mut self, u: &[DVec2], dx: &[DVec2], dt: f64) -> Vec<BodyForce> {
        let nb = u.len();
        if nb == 0 {
            return Vec::new();
        }
        self.set_step_motion(u, dx);
        self.set_dt(dt);
        let n = self.blocks();
        let b = self.buffers();
        self.gpu.submit(
            b,
            vec![
                ("virtual_force", [n, 1, 1]),
                ("sum_blocks", [n, nb as u32, 1]),
                ("sum_final", [1, 1, 1]),
            ],
        );
        let rows: Vec<f64> = self
            .gpu
            .read(&b.results, (layout::RESULT_FORCES * 32) as u64, nb * 4);
        self.count_traffic(nb * 32);
        rows.chunks(4)
            .map(|r| BodyForce {
                f_ib: DVec2::new(r[0], r[1]),
                inside_mass: r[2],
                inside_count: r[3] as usize,
            })
            .collect()
    }

    fn after_step(
        &mut self,
        damping: &[DampingLayer],
        dt: f64,
        bodies: &[BodyKinematics],
        forcing: Forcing,
    ) -> (usize, usize) {
        assert!(
            damping.len() <= f::MAX_LAYERS,
            "at most {} damping layers",
            f::MAX_LAYERS
        );
        for (k, l) in damping.iter().enumerate() {
            let s = f::LAYERS + f::LAYER_SLOTS * k;
            self.fp[s] = l.axis as f64;
            self.fp[s + 1] = l.inner;
            self.fp[s + 2] = l.wall;
            self.fp[s + 3] = match l.strength {
                Strength::PerStep => -1.0,
                Strength::Rate(r) => r * dt,
            };
        }
        self.write_fp(f::LAYERS..f::LEN);
        self.ip[i::N_LAYERS] = damping.len() as u32;
        self.ip[i::FORCING] = match forcing {
            Forcing::Volume => layout::FORCING_VOLUME,
            Forcing::BodyParticles => layout::FORCING_BODY_PARTICLES,
        };
        self.set_kinematics(bodies);
        self.write_ip();
        let b = self.buffers();
        self.gpu.clear(&b.counters);
        self.over_slots(&["damp_and_remove", "volume_of_solid"]);
        let c: Vec<u32> = self.gpu.read(&b.counters, 0, layout::N_COUNTERS);
        self.count_traffic(layout::N_COUNTERS * 4);
        let removed = &c[layout::COUNTER_REMOVED..layout::COUNTER_REMOVED + 3];
        let captured = c[layout::COUNTER_CAPTURED] as usize;
        for (k, r) in removed.iter().enumerate() {
            self.counts[k] -= *r as usize;
        }
        self.counts[Kind::Fluid as usize] -= captured;
        self.counts[Kind::Body as usize] += captured;
        (removed.iter().map(|&r| r as usize).sum(), captured)
    }

    fn advance_history(&mut self) {
        let b = self.buffers();
        self.gpu.copy(&b.rate_n, &b.rate_prev);
        self.gpu.copy(&b.rate_new, &b.rate_n);
    }

    fn reductions(&self) -> Reductions {
        let b = self.buffers();
        let n = self.blocks();
        self.gpu
            .submit(b, vec![("max_blocks", [n, 1, 1]), ("max_final", [1, 1, 1])]);
        let r: Vec<f64> = self
            .gpu
            .read(&b.results, (layout::RESULT_MAX * 32) as u64, 2);
        self.count_traffic(16);
        Reductions {
            a_max: r[0],
            mu_max: r[1],
        }
    }

    fn check(&self, band: [f64; 2]) -> Option<BadParticle> {
        let b = self.buffers();
        let bytes: &[u8] = bytemuck::cast_slice(&band);
        self.gpu
            .queue
            .write_buffer(&b.fp, (f::BAND_LO * 8) as u64, bytes);
        self.gpu.queue.write_buffer(
            &b.counters,
            (layout::COUNTER_BAD * 4) as u64,
            bytemuck::cast_slice(&[u32::MAX]),
        );
        self.over_slots(&["check"]);
        let bad: Vec<u32> = self
            .gpu
            .read(&b.counters, (layout::COUNTER_BAD * 4) as u64, 1);
        self.count_traffic(bytes.len() + 8);
        if bad[0] == u32::MAX {
            return None;
        }
        let id = bad[0];
        let slot = self
            .ids
            .binary_search(&id)
            .expect("a bad id is a slot's id");
        let (p, _) = self.gpu.read_state(b, slot, 1);
        let quantity = BadParticle::quantity(p.x[0], p.v[0], p.rho[0], p.kind[0], band);
        Some(BadParticle {
            id,
            x: p.x[0],
            quantity,
        })
    }

    fn fastest(&self) -> Option<FastestParticle> {
        dfibsph::backend::host::fastest_of(&self.download())
    }

    fn bytes_per_particle(&self) -> f64 {
        self.buffers
            .as_ref()
            .map_or(0.0, |b| b.bytes() as f64 / self.slots.max(1) as f64)
    }

    /// The kernels run asynchronously on the device: the host cannot time them by
    /// phase without waiting on each, so the profile stays empty.
    fn profile(&self) -> Profile {
        Profile::default()
    }

    fn traffic_per_step(&self) -> Option<f64> {
        let (b, s) = self.traffic.get();
        Some(b as f64 / s.max(1) as f64)
    }
}

/// Offers this backend to `BackendKind::Gpu` and `BackendKind::Auto` for the rest of the
/// process (`dfibsph::backend::provide_gpu`).
pub fn provide() {
    dfibsph::backend::provide_gpu(dfibsph::backend::GpuProvider {
        probe: || probe().map_err(|e| e.to_string()),
        open: |setting| {
            GpuBackend::open(setting)
                .map(|b| Box::new(b) as Box<dyn Backend>)
                .map_err(|e| e.to_string())
        },
    });
}

/// The particle kind of a kind tag of the kernels (`GONE` slots are filtered out
/// before a state leaves the backend).
pub(crate) fn kind_of(k: u32) -> Kind {
    match k {
        0 => Kind::Fluid,
        1 => Kind::Wall,
        _ => Kind::Body,
    }
}

#[cfg(test)]
mod tests;
