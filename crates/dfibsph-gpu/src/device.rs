//! The wgpu side of the GPU backend: the adapter and device, the compiled kernels, the
//! device buffers of a particle state and the transfers to and from them.

use crate::kind_of;
use crate::layout::{self, WG};
use dfibsph::equations::correction::CorrectionMode;
use dfibsph::equations::momentum::BodyNoSlip;
use dfibsph::particles::Particles;
use glam::DVec2;
use std::collections::HashMap;

/// The kernels of `step.wgsl`, each compiled as a pipeline of its own.
const KERNELS: [&str; 21] = [
    "bin_count",
    "scan_blocks",
    "scan_top",
    "scan_add",
    "bin_scatter",
    "bin_sort",
    "predict",
    "predict_bodies",
    "near_bodies",
    "sweep_moments",
    "sweep_gradients",
    "sweep_rates",
    "correct",
    "virtual_force",
    "sum_blocks",
    "sum_final",
    "damp_and_remove",
    "volume_of_solid",
    "max_blocks",
    "max_final",
    "check",
];

/// The bindings of `step.wgsl`, in binding order; the first three are read only.
const BINDINGS: usize = 24;

/// The most bodies one state may hold (rows of the force reduction).
pub const MAX_BODIES: usize = 16;

/// Why the GPU backend cannot run.
#[derive(Debug, Clone, PartialEq)]
pub enum GpuError {
    NoAdapter {
        tried: String,
    },
    NoF64 {
        adapter: String,
    },
    Device {
        adapter: String,
        reason: String,
    },
    OutOfMemory {
        particles: usize,
        bytes: u64,
        reason: String,
    },
}

impl std::fmt::Display for GpuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GpuError::NoAdapter { tried } => {
                write!(f, "no GPU adapter found (APIs tried: {tried})")
            }
            GpuError::NoF64 { adapter } => write!(
                f,
                "GPU adapter {adapter} has no 64-bit floats in shaders (SHADER_F64), which the gpu backend needs"
            ),
            GpuError::Device { adapter, reason } => {
                write!(f, "GPU adapter {adapter} could not open a device: {reason}")
            }
            GpuError::OutOfMemory {
                particles,
                bytes,
                reason,
            } => write!(
                f,
                "out of GPU memory: {particles} particles ask for {:.1} MiB ({reason})",
                *bytes as f64 / (1024.0 * 1024.0)
            ),
        }
    }
}

impl std::error::Error for GpuError {}

fn apis() -> wgpu::Backends {
    wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12
}

fn api_names() -> String {
    "Vulkan, Metal, DX12".to_string()
}

fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {})", info.name, info.backend, info.driver)
}

/// The adapter the gpu backend would take: the first with 64-bit floats in shaders,
/// preferring a discrete GPU. Its description, or why there is none.
pub fn probe() -> Result<String, GpuError> {
    find_adapter().map(|a| describe(&a.get_info()))
}

fn find_adapter() -> Result<wgpu::Adapter, GpuError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = apis();
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(apis()));
    if adapters.is_empty() {
        return Err(GpuError::NoAdapter { tried: api_names() });
    }
    let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    adapters.sort_by_key(rank);
    let first = describe(&adapters[0].get_info());
    adapters
        .into_iter()
        .find(|a| a.features().contains(wgpu::Features::SHADER_F64))
        .ok_or(GpuError::NoF64 { adapter: first })
}

/// An open device with the kernels compiled for one scheme.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    layout: wgpu::BindGroupLayout,
    pipelines: HashMap<&'static str, wgpu::ComputePipeline>,
}

/// The device buffers of one particle state (see the bindings of `step.wgsl`).
pub struct Buffers {
    pub fp: wgpu::Buffer,
    pub ip: wgpu::Buffer,
    pub bodies: wgpu::Buffer,
    pub xv: wgpu::Buffer,
    pub rpm: wgpu::Buffer,
    pub tags: wgpu::Buffer,
    pub rate_prev: wgpu::Buffer,
    pub rate_n: wgpu::Buffer,
    pub rate_new: wgpu::Buffer,
    pub aux: wgpu::Buffer,
    pub cell_count: wgpu::Buffer,
    pub results: wgpu::Buffer,
    pub counters: wgpu::Buffer,
    all: Vec<wgpu::Buffer>,
    group: wgpu::BindGroup,
}

impl Buffers {
    /// Bytes held on the device.
    pub fn bytes(&self) -> u64 {
        self.all.iter().map(|b| b.size()).sum()
    }
}

impl Gpu {
    pub fn open(mode: CorrectionMode, slip: BodyNoSlip) -> Result<Self, GpuError> {
        let adapter = find_adapter()?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("dfibsph"),
            required_features: wgpu::Features::SHADER_F64,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: describe(&info),
            reason: e.to_string(),
        })?;
        let entry = |binding: u32| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage {
                    read_only: binding < 3,
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let entries: Vec<_> = (0..BINDINGS as u32).map(entry).collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("step"),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("step"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let source = format!(
            "{}{}",
            layout::header(mode, slip),
            include_str!("step.wgsl")
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("step.wgsl"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let pipelines = KERNELS
            .iter()
            .map(|&k| {
                let p = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(k),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(k),
                    compilation_options: Default::default(),
                    cache: None,
                });
                (k, p)
            })
            .collect();
        Ok(Gpu {
            device,
            queue,
            info,
            limits,
            layout,
            pipelines,
        })
    }

    /// The adapter's largest storage-buffer binding, in bytes.
    #[cfg(test)]
    pub fn max_binding(&self) -> u64 {
        self.limits.max_storage_buffer_binding_size
    }

    pub fn adapter_name(&self) -> String {
        describe(&self.info)
    }

    /// Buffers for `n` particles, `cells` cells, `blocks` workgroups of slots.
    pub fn allocate(&self, n: usize, cells: usize, blocks: usize) -> Result<Buffers, GpuError> {
        let n = n.max(1);
        let sizes: [(&str, usize); BINDINGS] = [
            ("fp", layout::f::LEN * 8),
            ("ip", layout::i::LEN * 4),
            ("bodies", MAX_BODIES * layout::body::STRIDE * 8),
            ("xv", n * 32),
            ("rpm", n * 32),
            ("tags", n * 16),
            ("start_xv", n * 32),
            ("start_rho", n * 8),
            ("rate_prev", n * 32),
            ("rate_n", n * 32),
            ("rate_star", n * 32),
            ("rate_new", n * 32),
            ("near", n * 64),
            ("corr", n * 96),
            ("aux", n * 32),
            ("mu", n * 8),
            ("cell_count", cells * 4),
            ("cell_start", (cells + 1) * 4),
            ("sorted", n * 4),
            ("block_sums", (cells.div_ceil(WG as usize) + 1) * 4),
            ("contrib", n * 32),
            ("partials", blocks.max(1) * MAX_BODIES * 32),
            ("results", (layout::RESULT_FORCES + MAX_BODIES) * 32),
            ("counters", layout::N_COUNTERS * 4),
        ];
        let total: u64 = sizes.iter().map(|s| s.1 as u64).sum();
        let oom = |reason: String| GpuError::OutOfMemory {
            particles: n,
            bytes: total,
            reason,
        };
        let max_binding = self.limits.max_storage_buffer_binding_size;
        if let Some((name, size)) = sizes.iter().find(|s| s.1 as u64 > max_binding) {
            return Err(oom(format!(
                "buffer `{name}` of {:.1} MiB is over the adapter's largest binding of {:.1} MiB",
                *size as f64 / 1048576.0,
                max_binding as f64 / 1048576.0
            )));
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let usage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let all: Vec<wgpu::Buffer> = sizes
            .iter()
            .map(|&(name, size)| {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(name),
                    size: size.next_multiple_of(32) as u64,
                    usage,
                    mapped_at_creation: false,
                })
            })
            .collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(oom(e.to_string()));
        }
        let entries: Vec<_> = all
            .iter()
            .enumerate()
            .map(|(k, b)| wgpu::BindGroupEntry {
                binding: k as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("step"),
            layout: &self.layout,
            entries: &entries,
        });
        let at = |k: usize| all[k].clone();
        Ok(Buffers {
            fp: at(0),
            ip: at(1),
            bodies: at(2),
            xv: at(3),
            rpm: at(4),
            tags: at(5),
            rate_prev: at(8),
            rate_n: at(9),
            rate_new: at(11),
            aux: at(14),
            cell_count: at(16),
            results: at(22),
            counters: at(23),
            all,
            group,
        })
    }

    /// Run `kernels` (name, workgroups) in order, in one submission.
    pub fn submit(&self, b: &Buffers, kernels: Vec<(&str, [u32; 3])>) {
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &b.group, &[]);
            for (k, [x, y, z]) in kernels {
                if x == 0 || y == 0 || z == 0 {
                    continue;
                }
                pass.set_pipeline(&self.pipelines[k]);
                pass.dispatch_workgroups(x, y, z);
            }
        }
        self.queue.submit([enc.finish()]);
    }

    pub fn clear(&self, buf: &wgpu::Buffer) {
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.clear_buffer(buf, 0, None);
        self.queue.submit([enc.finish()]);
    }

    pub fn copy(&self, from: &wgpu::Buffer, to: &wgpu::Buffer) {
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(from, 0, to, 0, from.size().min(to.size()));
        self.queue.submit([enc.finish()]);
    }

    /// `count` values of type T from `buf` at byte `offset`, waiting for the device.
    pub fn read<T: bytemuck::Pod>(&self, buf: &wgpu::Buffer, offset: u64, count: usize) -> Vec<T> {
        let size = (count * std::mem::size_of::<T>()) as u64;
        let padded = size.next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(buf, offset, &staging, 0, padded);
        self.queue.submit([enc.finish()]);
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .expect("the GPU device was lost");
        rx.recv()
            .expect("the map callback ran")
            .expect("a readback buffer maps");
        let view = slice.get_mapped_range().expect("a mapped range");
        let out = bytemuck::cast_slice::<u8, T>(&view[..size as usize]).to_vec();
        drop(view);
        staging.unmap();
        out
    }

    /// Write a particle state (in slot order) into the state buffers.
    pub fn write_state(&self, b: &Buffers, p: &Particles) {
        let n = p.len();
        let mut xv = Vec::with_capacity(4 * n);
        let mut rpm = Vec::with_capacity(4 * n);
        let mut tags = Vec::with_capacity(4 * n);
        let mut rate_n = Vec::with_capacity(4 * n);
        let mut rate_prev = Vec::with_capacity(4 * n);
        for k in 0..n {
            xv.extend([p.x[k].x, p.x[k].y, p.v[k].x, p.v[k].y]);
            rpm.extend([p.rho[k], p.p[k], p.mass[k], p.eta[k]]);
            tags.extend([p.id[k], p.kind[k] as u32, p.owner[k], 0]);
            rate_n.extend([p.acc[k].x, p.acc[k].y, p.drho[k], 0.0]);
            rate_prev.extend([p.acc_prev[k].x, p.acc_prev[k].y, p.drho_prev[k], 0.0]);
        }
        let q = &self.queue;
        q.write_buffer(&b.xv, 0, bytemuck::cast_slice(&xv));
        q.write_buffer(&b.rpm, 0, bytemuck::cast_slice(&rpm));
        q.write_buffer(&b.tags, 0, bytemuck::cast_slice(&tags));
        q.write_buffer(&b.rate_n, 0, bytemuck::cast_slice(&rate_n));
        q.write_buffer(&b.rate_prev, 0, bytemuck::cast_slice(&rate_prev));
    }

    /// The state of slots `first..first + n`, with each slot's kind tag as the kernels
    /// hold it (`GONE` included).
    pub fn read_state(&self, b: &Buffers, first: usize, n: usize) -> (Particles, Vec<u32>) {
        let at = |k: usize| (first * k) as u64;
        let xv: Vec<f64> = self.read(&b.xv, at(32), 4 * n);
        let rpm: Vec<f64> = self.read(&b.rpm, at(32), 4 * n);
        let tags: Vec<u32> = self.read(&b.tags, at(16), 4 * n);
        let rate_n: Vec<f64> = self.read(&b.rate_n, at(32), 4 * n);
        let rate_prev: Vec<f64> = self.read(&b.rate_prev, at(32), 4 * n);
        let v2 = |a: &[f64], k: usize, o: usize| DVec2::new(a[4 * k + o], a[4 * k + o + 1]);
        let mut p = Particles::default();
        let mut raw = Vec::with_capacity(n);
        for k in 0..n {
            p.id.push(tags[4 * k]);
            raw.push(tags[4 * k + 1]);
            p.kind.push(kind_of(tags[4 * k + 1]));
            p.owner.push(tags[4 * k + 2]);
            p.x.push(v2(&xv, k, 0));
            p.v.push(v2(&xv, k, 2));
            p.rho.push(rpm[4 * k]);
            p.p.push(rpm[4 * k + 1]);
            p.mass.push(rpm[4 * k + 2]);
            p.eta.push(rpm[4 * k + 3]);
            p.acc.push(v2(&rate_n, k, 0));
            p.drho.push(rate_n[4 * k + 2]);
            p.acc_prev.push(v2(&rate_prev, k, 0));
            p.drho_prev.push(rate_prev[4 * k + 2]);
        }
        (p, raw)
    }
}
