//! The compiled kernels: the WGSL sources (one module, `kernels/*.wgsl`, sharing one bind
//! group layout) specialised to a precision and to the slot capacities, and one compute
//! pipeline per entry point. Device buffers live apart, in `buffers.rs`.

use super::GpuPrecision;
use crate::math;

/// Threads per workgroup of every kernel.
pub(super) const WG: u32 = 64;
/// Number of storage buffers bound (see `kernels/common.wgsl`).
pub(super) const BINDINGS: u32 = 31;

const COMMON: &str = include_str!("kernels/common.wgsl");
const NEIGHBOURS: &str = include_str!("kernels/neighbours.wgsl");
const FORCES: &str = include_str!("kernels/forces.wgsl");
const BODIES: &str = include_str!("kernels/bodies.wgsl");
const WALLS: &str = include_str!("kernels/walls.wgsl");
const BONDS: &str = include_str!("kernels/bonds.wgsl");

/// Math the two precisions provide differently: Vulkan's GLSL.std.450 has no 64-bit sin, cos
/// or pow, so the f64 path evaluates them itself: the CPU's [`math::sin_cos`] from its
/// constants ([`f64_sin_cos`]; WGSL's `round` is to nearest, ties to even, as the CPU's shift),
/// and Newton steps on an f32 cube root.
const F32_MATH: &str = "
alias real = f32;
fn r_sincos(x: real) -> vec2<real> { return vec2<real>(sin(x), cos(x)); }
fn r_cbrt(x: real) -> real { if (x <= 0.0) { return 0.0; } return pow(x, 1.0 / 3.0); }
";

const F64_CBRT: &str = "
fn r_cbrt(x: real) -> real {
    if (x <= 0.0) { return 0.0; }
    var y = real(pow(f32(x), 1.0 / 3.0));
    y = y - (y * y * y - x) / (3.0 * y * y);
    y = y - (y * y * y - x) / (3.0 * y * y);
    y = y - (y * y * y - x) / (3.0 * y * y);
    return y;
}
";

/// `r_sincos` in f64: [`math::sin_cos`] line by line, its constants written in.
fn f64_sin_cos() -> String {
    // c0 + r2 * (c1 + r2 * (... + r2 * cn)): the CPU's Horner fold, operation for operation.
    let horner = |c: &[f64]| {
        let mut t = format!("{:?}", c[c.len() - 1]);
        for ci in c[..c.len() - 1].iter().rev() {
            t = format!("{ci:?} + r2 * ({t})");
        }
        t
    };
    format!(
        "fn r_sincos(x: real) -> vec2<real> {{
    let k = round(x * {two_over_pi:?});
    let q = i32(k) & 3;
    let r = (x - k * {hi:?}) - k * {lo:?};
    let r2 = r * r;
    let s = r * ({sin});
    let c = {cos};
    let odd = (q & 1) != 0;
    let a = select(s, c, odd);
    let b = select(c, s, odd);
    return vec2<real>(select(a, -a, (q & 2) != 0), select(b, -b, ((q + 1) & 2) != 0));
}}
",
        two_over_pi = core::f64::consts::FRAC_2_PI,
        hi = math::PIO2_HI,
        lo = math::PIO2_LO,
        sin = horner(&math::SIN_TAYLOR),
        cos = horner(&math::COS_TAYLOR),
    )
}

/// The full WGSL source for a precision and capacities.
pub(super) fn source(precision: GpuPrecision, max_neighbours: u32, max_walls: u32) -> String {
    let math = match precision {
        GpuPrecision::F32 => F32_MATH.to_string(),
        GpuPrecision::F64 => format!("\nalias real = f64;\n{}{F64_CBRT}", f64_sin_cos()),
    };
    format!(
        "{math}\nconst MAXN: u32 = {max_neighbours}u;\nconst MAXW: u32 = {max_walls}u;\n\
         const WG: u32 = {WG}u;\n{}{}{COMMON}\n{NEIGHBOURS}\n{BONDS}\n{FORCES}\n{BODIES}\n{WALLS}",
        layout_constants(),
        law_constants()
    )
}

/// The host's record layouts as WGSL constants (`const PS: u32 = 16u;` ...).
fn layout_constants() -> String {
    super::buffers::LAYOUT
        .iter()
        .map(|(name, value)| format!("const {name}: u32 = {value}u;\n"))
        .collect()
}

/// The registries' law and bond codes as WGSL constants (`const LAW_LINEAR: u32 = 0u;` ...,
/// `const BOND_CONTACT: u32 = 0u;` ...).
fn law_constants() -> String {
    let laws = crate::contact::LawKind::ALL
        .iter()
        .map(|l| (l.wgsl_constant(), l.code()));
    let bonds = crate::bond::BondKind::ALL
        .iter()
        .map(|b| (b.wgsl_constant(), b.code()));
    laws.chain(bonds)
        .map(|(name, code)| format!("const {name}: u32 = {code}u;\n"))
        .collect()
}

/// Every entry point, in the order a step runs them (the last two on demand).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kernel {
    PlanRebuild,
    GridCount,
    GridBin,
    ScanLocal,
    ScanTop,
    ScanAdd,
    GridScatter,
    BuildRows,
    CommitRows,
    BuildLower,
    FinishRebuild,
    BondForces,
    ContactForces,
    IntegrateBodies,
    WallPartial,
    WallFinal,
    EnergyPartial,
    EnergyFinal,
}

impl Kernel {
    pub(super) const ALL: [Kernel; 18] = [
        Kernel::PlanRebuild,
        Kernel::GridCount,
        Kernel::GridBin,
        Kernel::ScanLocal,
        Kernel::ScanTop,
        Kernel::ScanAdd,
        Kernel::GridScatter,
        Kernel::BuildRows,
        Kernel::CommitRows,
        Kernel::BuildLower,
        Kernel::FinishRebuild,
        Kernel::BondForces,
        Kernel::ContactForces,
        Kernel::IntegrateBodies,
        Kernel::WallPartial,
        Kernel::WallFinal,
        Kernel::EnergyPartial,
        Kernel::EnergyFinal,
    ];

    fn entry(self) -> &'static str {
        match self {
            Kernel::PlanRebuild => "plan_rebuild",
            Kernel::GridCount => "grid_count",
            Kernel::GridBin => "grid_bin",
            Kernel::ScanLocal => "scan_local",
            Kernel::ScanTop => "scan_top",
            Kernel::ScanAdd => "scan_add",
            Kernel::GridScatter => "grid_scatter",
            Kernel::BuildRows => "build_rows",
            Kernel::CommitRows => "commit_rows",
            Kernel::BuildLower => "build_lower",
            Kernel::FinishRebuild => "finish_rebuild",
            Kernel::BondForces => "bond_forces",
            Kernel::ContactForces => "contact_forces",
            Kernel::IntegrateBodies => "integrate_bodies",
            Kernel::WallPartial => "wall_partial",
            Kernel::WallFinal => "wall_final",
            Kernel::EnergyPartial => "energy_partial",
            Kernel::EnergyFinal => "energy_final",
        }
    }
}

/// The rebuild kernels, dispatched indirectly with the workgroup counts `plan_rebuild` writes,
/// each with the index of its count in the indirect buffer (see `kernels/neighbours.wgsl`).
pub(super) const REBUILD: [(Kernel, usize); 10] = [
    (Kernel::GridCount, PLAN_CELLS),
    (Kernel::GridBin, PLAN_PEBBLES),
    (Kernel::ScanLocal, PLAN_SCAN_BLOCKS),
    (Kernel::ScanTop, PLAN_ONE),
    (Kernel::ScanAdd, PLAN_CELLS),
    (Kernel::GridScatter, PLAN_PEBBLES),
    (Kernel::BuildRows, PLAN_PEBBLES),
    (Kernel::CommitRows, PLAN_PEBBLES),
    (Kernel::BuildLower, PLAN_PEBBLES),
    (Kernel::FinishRebuild, PLAN_ONE),
];
/// Index of the workgroup count over the grid's cells.
pub(super) const PLAN_CELLS: usize = 0;
/// Index of the workgroup count over the pebbles.
pub(super) const PLAN_PEBBLES: usize = 1;
/// Index of the prefix sum's block count.
pub(super) const PLAN_SCAN_BLOCKS: usize = 2;
/// Index of the single workgroup.
pub(super) const PLAN_ONE: usize = 3;
/// Number of counts (`NPLAN` in the WGSL).
pub(super) const NPLAN: usize = 4;

/// The compiled pipelines and their layouts: group 0 (every state buffer) for all, group 1 (the
/// rebuild's indirect arguments) for `plan_rebuild` alone.
pub(super) struct Kernels {
    pub layout: wgpu::BindGroupLayout,
    pub plan_layout: wgpu::BindGroupLayout,
    pipelines: Vec<wgpu::ComputePipeline>,
}

impl Kernels {
    /// Compiles every entry point.
    pub fn new(
        device: &wgpu::Device,
        precision: GpuPrecision,
        max_neighbours: u32,
        max_walls: u32,
    ) -> Kernels {
        let entries: Vec<wgpu::BindGroupLayoutEntry> = (0..BINDINGS)
            .map(|binding| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: false },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("granular"),
            entries: &entries,
        });
        let plan_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("rebuild plan"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                ..entries[0]
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("granular"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let plan_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("rebuild plan"),
            bind_group_layouts: &[Some(&layout), Some(&plan_layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("granular"),
            source: wgpu::ShaderSource::Wgsl(source(precision, max_neighbours, max_walls).into()),
        });
        let pipelines = Kernel::ALL
            .iter()
            .map(|k| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(k.entry()),
                    layout: Some(if *k == Kernel::PlanRebuild {
                        &plan_pipeline_layout
                    } else {
                        &pipeline_layout
                    }),
                    module: &module,
                    entry_point: Some(k.entry()),
                    compilation_options: Default::default(),
                    cache: None,
                })
            })
            .collect();
        Kernels {
            layout,
            plan_layout,
            pipelines,
        }
    }

    /// The pipeline of a kernel.
    pub fn pipeline(&self, k: Kernel) -> &wgpu::ComputePipeline {
        &self.pipelines[k as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Asserts that `function` of `source` has a `case` of each constant.
    fn assert_cases(source: &str, function: &str, constants: impl Iterator<Item = String>) {
        let start = source.find(function).expect(function);
        let end = source[start + 1..]
            .find("\nfn ")
            .map_or(source.len(), |e| start + 1 + e);
        let body = &source[start..end];
        for constant in constants {
            let case = format!("case {constant}:");
            assert!(body.contains(&case), "{function}: no `{case}`");
        }
    }

    /// The kernels implement every law of the core's registry: the two functions that switch on
    /// a pair's law have a `case` of each registered law's constant (a law added to the
    /// registry without its WGSL would otherwise run as none).
    #[test]
    fn every_registered_law_has_its_case_in_the_kernels() {
        for function in ["fn law_normal(", "fn law_shear_stiffness("] {
            let laws = crate::contact::LawKind::ALL.iter();
            assert_cases(COMMON, function, laws.map(|l| l.wgsl_constant()));
        }
    }

    /// The bond kernel steps every registered bond kind: `bond_forces` has a `case` of each
    /// kind's constant (a kind without it would put nothing on its bodies).
    #[test]
    fn every_registered_bond_kind_has_its_case_in_the_kernels() {
        let kinds = crate::bond::BondKind::ALL.iter();
        assert_cases(BONDS, "fn bond_forces(", kinds.map(|k| k.wgsl_constant()));
    }

    /// Both precisions' sources parse and validate with naga (no adapter needed).
    #[test]
    fn sources_validate() {
        for (precision, caps) in [
            (GpuPrecision::F32, naga::valid::Capabilities::empty()),
            (GpuPrecision::F64, naga::valid::Capabilities::FLOAT64),
        ] {
            let src = source(precision, 16, 4);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
                .validate(&module)
                .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(&src)));
        }
    }
}
