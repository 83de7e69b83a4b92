//! Oriented elements for plane and space frames: the frame beam (axial, bending, torsion) and
//! the axial link (bar, spring or dashpot along a direction), each with its local-to-global
//! transformation.

use fem_core::{Dof, DofKind, Element, MassLumping, NodeId};
use nalgebra::{Matrix2, Matrix3, Matrix4, Vector3, matrix};

use crate::beam::{hermite_mass, hermite_stiffness};
use crate::error::{ElementError, non_negative, positive};
use crate::tapered_beam::{GAUSS5, TaperedBeam};

/// In which space an oriented element lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameDim {
    /// The x–y plane: per node Ux, Uy, Rz (frames) or Ux, Uy (links).
    Plane,
    /// Space: per node Ux, Uy, Uz, Rx, Ry, Rz (frames) or Ux, Uy, Uz (links).
    Space,
}

impl FrameDim {
    /// The DOF kinds of one frame node, in local order.
    pub fn frame_kinds(self) -> &'static [DofKind] {
        match self {
            FrameDim::Plane => &[DofKind::Ux, DofKind::Uy, DofKind::Rz],
            FrameDim::Space => &DofKind::ALL,
        }
    }

    /// The translation kinds of one node.
    pub fn translation_kinds(self) -> &'static [DofKind] {
        match self {
            FrameDim::Plane => &[DofKind::Ux, DofKind::Uy],
            FrameDim::Space => &[DofKind::Ux, DofKind::Uy, DofKind::Uz],
        }
    }
}

/// The local axes of a frame member: rows are the unit vectors x (along the member, from `a`
/// to `b`), y and z, in global coordinates.
///
/// In space the local y axis is `vecxz × x` (normalised) and z = x × y, as OpenSees's
/// `geomTransf Linear` with its `vecxz`: the vector lies in the local x–z plane. Bending in the
/// local x–y plane (v, θz) uses Iz, in the local x–z plane (w, θy) Iy. In the plane z is the
/// global z and y = z × x, so the plane element is the space element with vecxz = global z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameAxes {
    /// Member length, in m.
    pub length: f64,
    /// Rows: local x, y, z in global coordinates (dimensionless).
    pub rotation: Matrix3<f64>,
}

impl FrameAxes {
    const NAME: &'static str = "frame member";

    /// The axes of a member from `pa` to `pb` (m), with `vecxz` (any length, not parallel to the
    /// member; used only in space).
    pub fn try_new(dim: FrameDim, pa: [f64; 3], pb: [f64; 3], vecxz: [f64; 3]) -> Result<Self, ElementError> {
        let d = Vector3::from(pb) - Vector3::from(pa);
        let length = positive(Self::NAME, "length between its nodes (m)", d.norm())?;
        let x = d / length;
        let v = match dim {
            FrameDim::Plane => Vector3::z(),
            FrameDim::Space => Vector3::from(vecxz),
        };
        let y = v.cross(&x);
        let n = y.norm();
        if n.is_nan() || n <= 1e-9 * v.norm() {
            return Err(ElementError {
                element: Self::NAME,
                field: "orientation vector (vecxz)",
                value: n,
                requirement: "not parallel to the member (give another `orientation`)",
            });
        }
        let y = y / n;
        let z = x.cross(&y);
        Ok(Self { length, rotation: Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]) })
    }
}

/// The uncoupled parts of a frame member's local matrix: axial [u_a, u_b], torsion
/// [θx_a, θx_b], bending in the local x–y plane [v_a, θz_a, v_b, θz_b] and in the local x–z
/// plane [w_a, −θy_a, w_b, −θy_b] (Hermite order, so that the same 4×4 serves both planes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameParts {
    /// Axial, in N/m (stiffness) or kg (mass).
    pub axial: Matrix2<f64>,
    /// Torsion, in N·m/rad or kg·m².
    pub torsion: Matrix2<f64>,
    /// Bending in the local x–y plane (about z), Hermite order.
    pub bend_z: Matrix4<f64>,
    /// Bending in the local x–z plane (about y), Hermite order with −θy.
    pub bend_y: Matrix4<f64>,
}

impl FrameParts {
    fn scaled(mut self, factor: f64) -> Self {
        self.axial *= factor;
        self.torsion *= factor;
        self.bend_z *= factor;
        self.bend_y *= factor;
        self
    }

    /// Writes the local matrix (column-major, n = 6 in the plane, 12 in space) into `out`.
    fn local_into(&self, dim: FrameDim, out: &mut [f64]) {
        out.fill(0.0);
        let n = 3 * frame_nodes_block(dim);
        let mut put = |idx: &[usize], sign: &[f64], m: &dyn Fn(usize, usize) -> f64| {
            for (i, &r) in idx.iter().enumerate() {
                for (j, &c) in idx.iter().enumerate() {
                    out[c * n + r] += sign[i] * sign[j] * m(i, j);
                }
            }
        };
        match dim {
            FrameDim::Plane => {
                put(&[0, 3], &[1.0, 1.0], &|i, j| self.axial[(i, j)]);
                put(&[1, 2, 4, 5], &[1.0; 4], &|i, j| self.bend_z[(i, j)]);
            }
            FrameDim::Space => {
                put(&[0, 6], &[1.0, 1.0], &|i, j| self.axial[(i, j)]);
                put(&[3, 9], &[1.0, 1.0], &|i, j| self.torsion[(i, j)]);
                put(&[1, 5, 7, 11], &[1.0; 4], &|i, j| self.bend_z[(i, j)]);
                put(&[2, 4, 8, 10], &[1.0, -1.0, 1.0, -1.0], &|i, j| self.bend_y[(i, j)]);
            }
        }
    }
}

/// Number of 3-vectors per element: 2 nodes × (1 block in the plane, 2 in space).
fn frame_nodes_block(dim: FrameDim) -> usize {
    match dim {
        FrameDim::Plane => 2,
        FrameDim::Space => 4,
    }
}

/// The 3×3 block that maps a node's global 3-vector (translations or rotations) to local.
pub(crate) fn block_rotation(dim: FrameDim, r: &Matrix3<f64>) -> Matrix3<f64> {
    match dim {
        // [u, v, θz] local from [Ux, Uy, Rz] global: the in-plane rotation, θz unchanged.
        FrameDim::Plane => matrix![r[(0, 0)], r[(0, 1)], 0.0; r[(1, 0)], r[(1, 1)], 0.0; 0.0, 0.0, 1.0],
        FrameDim::Space => *r,
    }
}

/// K_g = Tᵀ K_l T for block-diagonal T = diag(q, q, ...), all n×n column-major.
fn to_global(local: &[f64], q: &Matrix3<f64>, out: &mut [f64]) {
    let n = (local.len() as f64).sqrt() as usize;
    let blocks = n / 3;
    for bi in 0..blocks {
        for bj in 0..blocks {
            let kl = Matrix3::from_fn(|i, j| local[(3 * bj + j) * n + 3 * bi + i]);
            let kg = q.transpose() * kl * q;
            for i in 0..3 {
                for j in 0..3 {
                    out[(3 * bj + j) * n + 3 * bi + i] = kg[(i, j)];
                }
            }
        }
    }
}

/// Section and material of a uniform frame member (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSection {
    /// Young's modulus E, in Pa.
    pub youngs_modulus: f64,
    /// Shear modulus G, in Pa (used only in space).
    pub shear_modulus: f64,
    /// Area A, in m².
    pub area: f64,
    /// Second moment about the local y axis Iy, in m⁴ (bending in the local x–z plane; space).
    pub iy: f64,
    /// Second moment about the local z axis Iz, in m⁴ (bending in the local x–y plane).
    pub iz: f64,
    /// Torsion constant J, in m⁴ (space).
    pub torsion_constant: f64,
    /// Density ρ, in kg/m³ (0: massless).
    pub density: f64,
}

impl FrameSection {
    /// A massless solid circular rod of `radius` (m) and Young's modulus E (Pa) for Plane
    /// frames: A = π R² (m²) and Iz = π R⁴ / 4 (m⁴); Iy, J and G are 0 (Plane members use none).
    pub fn plane_circular(youngs_modulus: f64, radius: f64) -> Self {
        FrameSection {
            youngs_modulus,
            shear_modulus: 0.0,
            area: std::f64::consts::PI * radius * radius,
            iy: 0.0,
            iz: crate::circular_second_moment(radius),
            torsion_constant: 0.0,
            density: 0.0,
        }
    }
}

/// An Euler–Bernoulli frame member at any orientation: axial stiffness EA/L, bending with the
/// cubic Hermite matrix (Eq. 2) in one plane (Plane) or two (Space, Iz and Iy), and in space
/// Saint-Venant torsion GJ/L (Przemieniecki 1968, §5.3; McGuire, Gallagher & Ziemian, *Matrix
/// Structural Analysis*, 2000, §4.3 and §9.1).
///
/// Global DOFs per node: Ux, Uy, Rz (Plane) or Ux, Uy, Uz, Rx, Ry, Rz (Space); the element
/// matrices are Tᵀ K_l T with T the block-diagonal rotation from [`FrameAxes`].
///
/// Mass (μ = ρA, kg/m): consistent = the axial bar mass μL/6·[2 1; 1 2], the Hermite bending mass
/// in each plane, and in space the torsional inertia ρJL/6·[2 1; 1 2] (ρJ: polar mass moment per
/// length; exact for a circle, an approximation otherwise); rotary inertia of the section in
/// bending is neglected (Euler–Bernoulli). Lumped = each node's half of the mass on every
/// global translation, written directly (isotropic, so no transformation and no rounding), and
/// no rotary inertia: the rotations are massless and modal analysis condenses them out, as for
/// the line beam. (A lumped twist inertia ρJL/2 would give an oblique member a singular 3×3
/// rotation block, ρJL/2·x xᵀ, with no massless DOF to condense.)
#[derive(Debug, Clone, PartialEq)]
pub struct FrameBeam {
    dofs: Vec<Dof>,
    dim: FrameDim,
    /// The member's axes and length.
    pub axes: FrameAxes,
    /// Local stiffness parts.
    pub stiffness: FrameParts,
    /// Mass per length ρA(ξ) = m₀ + m₁ξ + m₂ξ² along the member (ξ = s/L from `a`), in kg/m: the
    /// polynomial coefficients, for self-weight ([`crate::MemberLoad::self_weight`]).
    pub mass_per_length: [f64; 3],
    consistent: FrameParts,
    lumped: FrameParts,
}

fn bar2(k: f64) -> Matrix2<f64> {
    matrix![k, -k; -k, k]
}

fn bar_mass(total: f64, lumping: MassLumping) -> Matrix2<f64> {
    match lumping {
        MassLumping::Consistent => matrix![2.0, 1.0; 1.0, 2.0] * (total / 6.0),
        MassLumping::Lumped => Matrix2::identity() * (total / 2.0),
    }
}

impl FrameBeam {
    const NAME: &'static str = "frame beam";

    fn frame_dofs(dim: FrameDim, a: NodeId, b: NodeId) -> Result<Vec<Dof>, ElementError> {
        if a == b {
            return Err(ElementError {
                element: Self::NAME,
                field: "end nodes",
                value: a.0 as f64,
                requirement: "two different nodes",
            });
        }
        Ok([a, b].iter().flat_map(|&n| dim.frame_kinds().iter().map(move |&k| Dof::new(n, k))).collect())
    }

    /// A uniform member from `a` to `b` with `axes` and `section`.
    pub fn try_uniform(
        dim: FrameDim,
        a: NodeId,
        b: NodeId,
        axes: FrameAxes,
        s: &FrameSection,
    ) -> Result<Self, ElementError> {
        let l = axes.length;
        let e = positive(Self::NAME, "Young's modulus (Pa)", s.youngs_modulus)?;
        let area = positive(Self::NAME, "area (m^2)", s.area)?;
        let iz = positive(Self::NAME, "second moment Iz (m^4)", s.iz)?;
        let rho = non_negative(Self::NAME, "density (kg/m^3)", s.density)?;
        let (g, iy, j) = match dim {
            FrameDim::Plane => (0.0, 0.0, 0.0),
            FrameDim::Space => (
                positive(Self::NAME, "shear modulus (Pa)", s.shear_modulus)?,
                positive(Self::NAME, "second moment Iy (m^4)", s.iy)?,
                positive(Self::NAME, "torsion constant J (m^4)", s.torsion_constant)?,
            ),
        };
        let mu = rho * area;
        let mass = |lumping| FrameParts {
            axial: bar_mass(mu * l, lumping),
            torsion: bar_mass(rho * j * l, lumping),
            bend_z: hermite_mass(mu, l, lumping),
            bend_y: hermite_mass(mu, l, lumping),
        };
        let stiffness = FrameParts {
            axial: bar2(e * area / l),
            torsion: bar2(g * j / l),
            bend_z: hermite_stiffness(e * iz, l),
            bend_y: hermite_stiffness(e * iy.max(0.0), l),
        };
        Ok(Self {
            dofs: Self::frame_dofs(dim, a, b)?,
            dim,
            axes,
            stiffness,
            mass_per_length: [mu, 0.0, 0.0],
            consistent: mass(MassLumping::Consistent),
            lumped: mass(MassLumping::Lumped),
        })
    }

    /// A solid circular member whose radius varies linearly from `ra` at `a` to `rb` at `b`
    /// (m): bending from [`TaperedBeam`] in both planes, axial EπR_aR_b/L and torsion
    /// 3GπR_a³R_b³/(2L(R_a² + R_aR_b + R_b²)), both exact for the cone; masses integrated
    /// exactly by Gauss quadrature.
    #[allow(clippy::too_many_arguments)]
    pub fn try_tapered(
        dim: FrameDim,
        a: NodeId,
        b: NodeId,
        axes: FrameAxes,
        youngs_modulus: f64,
        shear_modulus: f64,
        radii: [f64; 2],
        density: f64,
    ) -> Result<Self, ElementError> {
        use std::f64::consts::PI;
        let l = axes.length;
        let t = TaperedBeam::try_new(a, b, l, youngs_modulus, radii[0], radii[1])?.try_with_density(density)?;
        let g = match dim {
            FrameDim::Plane => 0.0,
            FrameDim::Space => positive(Self::NAME, "shear modulus (Pa)", shear_modulus)?,
        };
        let [ra, rb] = radii;
        let r = |xi: f64| ra + (rb - ra) * xi;
        let k_t = 3.0 * g * PI * ra.powi(3) * rb.powi(3) / (2.0 * l * (ra * ra + ra * rb + rb * rb));
        // ∫ f(ξ) N_i N_j L dξ with linear N (degree ≤ 6 here, 5-point Gauss exact to 9).
        let linear_mass = |f: &dyn Fn(f64) -> f64| {
            let mut m = Matrix2::zeros();
            for (xi, w) in GAUSS5 {
                let n = nalgebra::Vector2::new(1.0 - xi, xi);
                m += (w * l * f(xi)) * n * n.transpose();
            }
            m
        };
        let area_mass = |xi: f64| density * PI * r(xi).powi(2);
        let polar_mass = |xi: f64| density * PI * r(xi).powi(4) / 2.0;
        let lump = |f: &dyn Fn(f64) -> f64| {
            let m = linear_mass(f);
            Matrix2::from_diagonal(&nalgebra::Vector2::new(m.row(0).sum(), m.row(1).sum()))
        };
        let bend_k = t.local_stiffness();
        Ok(Self {
            dofs: Self::frame_dofs(dim, a, b)?,
            dim,
            axes,
            stiffness: FrameParts {
                axial: bar2(youngs_modulus * PI * ra * rb / l),
                torsion: bar2(k_t),
                bend_z: bend_k,
                bend_y: bend_k,
            },
            mass_per_length: [ra * ra, 2.0 * ra * (rb - ra), (rb - ra) * (rb - ra)].map(|c| density * PI * c),
            consistent: FrameParts {
                axial: linear_mass(&area_mass),
                torsion: linear_mass(&polar_mass),
                bend_z: t.local_mass(MassLumping::Consistent),
                bend_y: t.local_mass(MassLumping::Consistent),
            },
            lumped: FrameParts {
                axial: lump(&area_mass),
                torsion: lump(&polar_mass),
                bend_z: t.local_mass(MassLumping::Lumped),
                bend_y: t.local_mass(MassLumping::Lumped),
            },
        })
    }

    /// The same member with every stiffness multiplied by `factor` (> 0): a stiff member standing
    /// for a rigid body (the paper's rigid wall), exact rigidity approached as 1/factor.
    pub fn try_stiffened(mut self, factor: f64) -> Result<Self, ElementError> {
        let factor = positive("rigid beam", "rigid_factor (-)", factor)?;
        self.stiffness = self.stiffness.scaled(factor);
        Ok(self)
    }

    /// Plane or space.
    pub fn dim(&self) -> FrameDim {
        self.dim
    }

    /// The nodes `(a, b)`.
    pub fn nodes(&self) -> (NodeId, NodeId) {
        (self.dofs[0].node, self.dofs[self.dofs.len() / 2].node)
    }

    /// The local stiffness matrix (column-major, local DOF order u, v, θz per node in the plane;
    /// u, v, w, θx, θy, θz in space).
    pub fn local_stiffness(&self) -> Vec<f64> {
        let n = self.dofs.len();
        let mut k = vec![0.0; n * n];
        self.stiffness.local_into(self.dim, &mut k);
        k
    }

    /// The element's global displacement vector (in [`Element::dofs`] order, m and rad) turned
    /// into the local frame.
    pub fn to_local(&self, global: &[f64]) -> Vec<f64> {
        let q = block_rotation(self.dim, &self.axes.rotation);
        global
            .chunks(3)
            .flat_map(|c| (q * Vector3::new(c[0], c[1], c[2])).iter().copied().collect::<Vec<_>>())
            .collect()
    }

    /// End forces in the local frame, K_l·u_l (N, N·m): the forces the nodes apply to the
    /// element, local DOF order (see [`FrameBeam::local_stiffness`]).
    pub fn local_end_forces(&self, global: &[f64]) -> Vec<f64> {
        let u = self.to_local(global);
        let n = u.len();
        let k = self.local_stiffness();
        (0..n).map(|i| (0..n).map(|j| k[j * n + i] * u[j]).sum()).collect()
    }

    fn global_into(&self, parts: &FrameParts, out: &mut [f64]) {
        let n = self.dofs.len();
        let mut local = [0.0; 144];
        parts.local_into(self.dim, &mut local[..n * n]);
        to_global(&local[..n * n], &block_rotation(self.dim, &self.axes.rotation), out);
    }
}

impl Element for FrameBeam {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        self.global_into(&self.stiffness, k);
    }

    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        match lumping {
            MassLumping::Consistent => self.global_into(&self.consistent, m),
            MassLumping::Lumped => {
                m.fill(0.0);
                let n = self.dofs.len();
                let per_node = n / 2;
                for (node, mass) in [self.lumped.axial[(0, 0)], self.lumped.axial[(1, 1)]].into_iter().enumerate() {
                    for k in 0..3 {
                        let i = node * per_node + k;
                        // Plane nodes have two translations (Ux, Uy) before Rz.
                        if self.dim == FrameDim::Space || k < 2 {
                            m[i * n + i] = mass;
                        }
                    }
                }
            }
        }
    }
}

/// What an [`AxialLink`] stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkKind {
    /// A bar (truss member or tendon): stiffness EA/L, with mass.
    Bar,
    /// A spring along the direction (may be zero-length).
    Spring,
    /// A viscous dashpot along the direction (damping only).
    Dashpot,
}

/// A two-node element acting only along a unit direction n: with the value s (stiffness in
/// N/m for a bar or spring, damping in N·s/m for a dashpot),
///
/// ```text
/// K (or C) = s · ⎡ nnᵀ  −nnᵀ ⎤
///                ⎣−nnᵀ   nnᵀ ⎦
/// ```
///
/// on the translations of both nodes. Its force is s·n·(u_b − u_a) (velocities for a dashpot),
/// tension positive. A bar's mass (total m) is consistent m/6·[2I I; I 2I] or lumped m/2·I on
/// all translations (the standard truss mass, moving with the nodes in every direction).
#[derive(Debug, Clone, PartialEq)]
pub struct AxialLink {
    dofs: Vec<Dof>,
    /// What the link stands for.
    pub kind: LinkKind,
    /// Unit direction n (global).
    pub direction: [f64; 3],
    /// Stiffness (N/m) or damping (N·s/m) along n.
    pub value: f64,
    /// Total mass, in kg (bars only).
    pub mass: f64,
}

impl AxialLink {
    /// A link of `kind` between `a` and `b` along `direction` (any non-zero length; normalised)
    /// with `value` ≥ 0.
    pub fn try_new(
        dim: FrameDim,
        kind: LinkKind,
        a: NodeId,
        b: NodeId,
        direction: [f64; 3],
        value: f64,
    ) -> Result<Self, ElementError> {
        let name = match kind {
            LinkKind::Bar => "bar",
            LinkKind::Spring => "axial spring",
            LinkKind::Dashpot => "axial dashpot",
        };
        let d = Vector3::from(direction);
        let len = positive(name, "direction vector length", d.norm())?;
        if dim == FrameDim::Plane && d.z != 0.0 {
            return Err(ElementError {
                element: name,
                field: "direction z component",
                value: d.z,
                requirement: "0 in a Plane model",
            });
        }
        if a == b {
            return Err(ElementError {
                element: name,
                field: "end nodes",
                value: a.0 as f64,
                requirement: "two different nodes",
            });
        }
        let dofs = [a, b].iter().flat_map(|&n| dim.translation_kinds().iter().map(move |&k| Dof::new(n, k))).collect();
        Ok(Self {
            dofs,
            kind,
            direction: (d / len).into(),
            value: non_negative(name, "stiffness or damping", value)?,
            mass: 0.0,
        })
    }

    /// The same bar with total mass `mass` (kg, ≥ 0).
    pub fn try_with_mass(mut self, mass: f64) -> Result<Self, ElementError> {
        self.mass = non_negative("bar", "mass (kg)", mass)?;
        Ok(self)
    }

    /// The elongation n·(u_b − u_a), in m, from the element's global DOF values.
    pub fn elongation(&self, global: &[f64]) -> f64 {
        let h = global.len() / 2;
        (0..h).map(|i| self.direction[i] * (global[h + i] - global[i])).sum()
    }

    fn pattern_into(&self, s: f64, out: &mut [f64]) {
        let n = self.dofs.len();
        let h = n / 2;
        for c in 0..n {
            for r in 0..n {
                let sign = if (r < h) == (c < h) { 1.0 } else { -1.0 };
                out[c * n + r] = sign * s * self.direction[r % h] * self.direction[c % h];
            }
        }
    }
}

impl Element for AxialLink {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        match self.kind {
            LinkKind::Dashpot => k.fill(0.0),
            _ => self.pattern_into(self.value, k),
        }
    }

    fn damping_into(&self, c: &mut [f64]) {
        match self.kind {
            LinkKind::Dashpot => self.pattern_into(self.value, c),
            _ => c.fill(0.0),
        }
    }

    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        m.fill(0.0);
        let n = self.dofs.len();
        let h = n / 2;
        let b = bar_mass(self.mass, lumping);
        for r in 0..n {
            for c in 0..n {
                if r % h == c % h {
                    m[c * n + r] = b[(r / h, c / h)];
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A steel-like section with distinct Iy, Iz and J (test fixture, also of `frame_load`).
    pub(crate) fn section() -> FrameSection {
        FrameSection {
            youngs_modulus: 200e9,
            shear_modulus: 80e9,
            area: 1e-3,
            iy: 2e-6,
            iz: 3e-6,
            torsion_constant: 4e-6,
            density: 7800.0,
        }
    }

    fn global(b: &FrameBeam) -> Vec<f64> {
        let n = b.dofs().len();
        let mut k = vec![0.0; n * n];
        b.stiffness_into(&mut k);
        k
    }

    #[test]
    fn rigid_motions_of_an_oblique_space_member_cost_nothing() {
        let (pa, pb) = ([0.1, -0.2, 0.3], [0.7, 0.4, -0.1]);
        let axes = FrameAxes::try_new(FrameDim::Space, pa, pb, [0.3, 0.2, 1.0]).unwrap();
        let b = FrameBeam::try_uniform(FrameDim::Space, NodeId(0), NodeId(1), axes, &section()).unwrap();
        let k = global(&b);
        let scale = k.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        // Six rigid motions: translations along x, y, z and rotations about each axis through
        // the origin (u = ω × p, θ = ω).
        for axis in 0..3 {
            let mut t = [0.0; 12];
            t[axis] = 1.0;
            t[6 + axis] = 1.0;
            let mut w = [0.0; 3];
            w[axis] = 1.0;
            let w = Vector3::from(w);
            let mut r = [0.0; 12];
            for (off, p) in [(0, pa), (6, pb)] {
                let u = w.cross(&Vector3::from(p));
                r[off..off + 3].copy_from_slice(u.as_slice());
                r[off + 3..off + 6].copy_from_slice(w.as_slice());
            }
            for mode in [t, r] {
                let f: f64 = (0..12).map(|i| (0..12).map(|j| k[j * 12 + i] * mode[j]).sum::<f64>().abs()).sum();
                // Entries of size EA/L ~ 1e8 cancel to rounding.
                assert!(f <= 1e-9 * scale, "rigid motion {mode:?} costs {f}");
            }
        }
        // Symmetric, and exactly six zero eigenvalues.
        let m = nalgebra::DMatrix::from_column_slice(12, 12, &k);
        assert!((&m - m.transpose()).abs().max() <= 1e-12 * scale);
        let positive = m.symmetric_eigen().eigenvalues.iter().filter(|&&v| v > 1e-9 * scale).count();
        assert_eq!(positive, 6);
    }

    #[test]
    fn axial_member_along_x_carries_ea_over_l() {
        let axes = FrameAxes::try_new(FrameDim::Plane, [0.0; 3], [2.0, 0.0, 0.0], [0.0; 3]).unwrap();
        let b = FrameBeam::try_uniform(FrameDim::Plane, NodeId(0), NodeId(1), axes, &section()).unwrap();
        let k = global(&b);
        assert!((k[0] - 200e9 * 1e-3 / 2.0).abs() <= 1e-6);
        assert!((k[6 + 1] - 12.0 * 200e9 * 3e-6 / 8.0).abs() <= 1e-6);
    }

    #[test]
    fn link_force_is_along_its_direction_and_mass_is_total() {
        let l = AxialLink::try_new(FrameDim::Space, LinkKind::Bar, NodeId(0), NodeId(1), [3.0, 4.0, 0.0], 10.0)
            .unwrap()
            .try_with_mass(2.0)
            .unwrap();
        let mut k = [0.0; 36];
        l.stiffness_into(&mut k);
        // A pull of node b along n by 1 m gives force 10 N along n at b.
        let u = [0.0, 0.0, 0.0, 0.6, 0.8, 0.0];
        let f: Vec<f64> = (0..6).map(|i| (0..6).map(|j| k[j * 6 + i] * u[j]).sum()).collect();
        assert!((f[3] - 6.0).abs() < 1e-12 && (f[4] - 8.0).abs() < 1e-12);
        assert!((l.elongation(&u) - 1.0).abs() < 1e-15);
        for lumping in [MassLumping::Consistent, MassLumping::Lumped] {
            let mut m = [0.0; 36];
            l.mass_into(&mut m, lumping);
            // A unit rigid translation along y carries the total mass.
            let t = [0.0, 1.0, 0.0, 0.0, 1.0, 0.0];
            let e: f64 = (0..6).map(|i| (0..6).map(|j| t[i] * m[j * 6 + i] * t[j]).sum::<f64>()).sum();
            assert!((e - 2.0).abs() < 1e-14, "{lumping:?}");
        }
    }

    #[test]
    fn mass_matrices_are_positive_and_carry_the_total_mass() {
        let axes = FrameAxes::try_new(FrameDim::Space, [0.0; 3], [0.3, -0.2, 0.1], [0.3, -0.5, 0.8]).unwrap();
        let b = FrameBeam::try_uniform(FrameDim::Space, NodeId(0), NodeId(1), axes, &section()).unwrap();
        let total = 7800.0 * 1e-3 * axes.length;
        for lumping in [MassLumping::Consistent, MassLumping::Lumped] {
            let mut m = vec![0.0; 144];
            b.mass_into(&mut m, lumping);
            let mat = nalgebra::DMatrix::from_column_slice(12, 12, &m);
            let eig = mat.clone().symmetric_eigen().eigenvalues;
            let min = eig.iter().fold(f64::INFINITY, |a, &v| a.min(v));
            if lumping == MassLumping::Consistent {
                assert!(min > 0.0, "{lumping:?}: {eig}");
            } else {
                assert!(min >= -1e-15, "{lumping:?}: {eig}");
            }
            for axis in 0..3 {
                let mut t = nalgebra::DVector::zeros(12);
                t[axis] = 1.0;
                t[6 + axis] = 1.0;
                let e = (t.transpose() * &mat * &t)[(0, 0)];
                assert!((e - total).abs() <= 1e-12 * total, "{lumping:?} axis {axis}: {e} vs {total}");
            }
        }
    }

    #[test]
    fn parallel_orientation_is_refused() {
        assert!(FrameAxes::try_new(FrameDim::Space, [0.0; 3], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0]).is_err());
        assert!(FrameAxes::try_new(FrameDim::Plane, [0.0; 3], [0.0; 3], [0.0; 3]).is_err());
    }
}
