//! Large deflection: corotational beams and bars through the nonlinear solver, against
//! references computed here independently of the program (the elastica by shooting, a circle,
//! the linear solve, the von Mises truss's closed form).

use fem_core::{
    Assembler, ConstraintMethod, Control, CoreError, Dof, DofKind, DofMap, Element, MatrixKind, NodeId,
    NonlinearSettings, NonlinearSolution, NonlinearSolver, StaticSolver,
};
use fem_elements::{AxialLink, CorotationalBar, CorotationalBeam, FrameDim, FrameSection, LinkKind};

fn dof(n: usize, kind: DofKind) -> Dof {
    Dof::new(NodeId(n), kind)
}

/// A cantilever of unit length along x, EI = 1 N·m², EA = 1e8 N (axial strain ≤ 1e-7 at
/// PL²/EI = 10, far below the 1e-4 checked), clamped at node 0, in `n` corotational elements.
fn cantilever(n: usize) -> Vec<CorotationalBeam> {
    let s = FrameSection {
        youngs_modulus: 1e8,
        shear_modulus: 0.0,
        area: 1.0,
        iy: 0.0,
        iz: 1e-8,
        torsion_constant: 0.0,
        density: 0.0,
    };
    CorotationalBeam::straight_chain(n, 1.0, &s).unwrap()
}

const CLAMP: [DofKind; 3] = [DofKind::Ux, DofKind::Uy, DofKind::Rz];

/// Solves `elements` clamped at node 0 with `load` on `(node, kind)`.
fn solve<E: Element>(
    elements: &[E],
    loads: &[((usize, DofKind), f64)],
    settings: NonlinearSettings,
) -> (DofMap, Result<NonlinearSolution, CoreError>) {
    let map = DofMap::from_elements(elements);
    let asm = Assembler::try_new(&map, elements).unwrap();
    let fixed: Vec<Dof> = CLAMP.iter().map(|&k| dof(0, k)).collect();
    let mut f = vec![0.0; map.len()];
    for &((node, kind), v) in loads {
        f[map.index(dof(node, kind)).unwrap()] += v;
    }
    let mut solver = NonlinearSolver::try_new(&map, &asm, elements, &fixed, settings).unwrap();
    let sol = solver.solve(&asm, elements, &f, &[0.0; 3], &mut |_, _| ());
    (map, sol)
}

/// The elastica of a cantilever of unit length with a dead tip force α = PL²/EI across its
/// axis: tip (L − x, y, θ) by shooting on the initial curvature, the ODE θ'' = −α cos θ,
/// x' = cos θ, y' = sin θ integrated by classical Runge–Kutta (4000 steps: error ~1e-13) and the
/// free-end condition θ'(1) = 0 met by bisection (κ₀ in [0, α]: θ'(1) < 0 at κ₀ = 0 and ≥ 0 at
/// κ₀ = α, since θ'(1) = κ₀ − α x(1)).
fn elastica(alpha: f64) -> [f64; 3] {
    let shoot = |k0: f64| {
        let steps = 4000;
        let h = 1.0 / steps as f64;
        let rhs = |s: [f64; 4]| [s[1], -alpha * s[0].cos(), s[0].cos(), s[0].sin()];
        let mut s = [0.0, k0, 0.0, 0.0];
        for _ in 0..steps {
            let add = |a: [f64; 4], b: [f64; 4], f: f64| std::array::from_fn::<f64, 4, _>(|i| a[i] + f * b[i]);
            let k1 = rhs(s);
            let k2 = rhs(add(s, k1, h / 2.0));
            let k3 = rhs(add(s, k2, h / 2.0));
            let k4 = rhs(add(s, k3, h));
            s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        s
    };
    let (mut lo, mut hi) = (0.0, alpha);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid)[1] < 0.0 { lo = mid } else { hi = mid }
    }
    let s = shoot(0.5 * (lo + hi));
    [1.0 - s[2], s[3], s[0]]
}

/// The FE tip (shortening along x, deflection along y, rotation) for α with `n` elements.
fn fe_tip(alpha: f64, n: usize, steps: usize) -> [f64; 3] {
    let beams = cantilever(n);
    let settings = NonlinearSettings { steps, ..Default::default() };
    let (map, sol) = solve(&beams, &[((n, DofKind::Uy), alpha)], settings);
    let u = sol.unwrap().displacements;
    let at = |k| u[map.index(dof(n, k)).unwrap()];
    [-at(DofKind::Ux), at(DofKind::Uy), at(DofKind::Rz)]
}

fn max_error(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn the_shooting_reference_reproduces_the_published_elastica() {
    // Mattiasson (1981), Int. J. Numer. Meth. Eng. 17:145, Table 1 (elliptic integrals, 5
    // digits): PL²/EI = 1: (L − x)/L = 0.05643, y/L = 0.30172, θ = 0.46135 rad; PL²/EI = 10:
    // 0.55500, 0.81061, 1.43029 rad.
    for (alpha, table) in [(1.0, [0.05643, 0.30172, 0.46135]), (10.0, [0.55500, 0.81061, 1.43029])] {
        let tip = elastica(alpha);
        assert!(max_error(tip, table) < 1e-5, "α = {alpha}: {tip:?}");
    }
}

#[test]
fn cantilever_tip_force_matches_the_elastica_and_converges_with_the_mesh() {
    // Corotational Hermite elements converge as h²: the error falls ~4× per halving (measured
    // 2.4e-3, 5.9e-4, 1.5e-4 at α = 10 for 8, 16, 32 elements); 64 elements bring the tip
    // displacements (in units of L) and rotation (rad) within 1e-4 of the elastica for PL²/EI
    // up to 10.
    for alpha in [0.1, 1.0, 10.0] {
        let exact = elastica(alpha);
        let errors: Vec<f64> = [16, 32, 64].iter().map(|&n| max_error(fe_tip(alpha, n, 10), exact)).collect();
        assert!(errors[2] < 1e-4, "α = {alpha}: errors {errors:?} for 16, 32, 64 elements");
        for w in errors.windows(2) {
            assert!(w[0] / w[1] > 3.0, "α = {alpha}: no h² convergence: {errors:?}");
        }
    }
}

/// The finer sweep (slow in debug): α from 0.1 to 10 with 128 elements, the h² error a
/// quarter of the 64-element one (≤ 3.7e-5 at α = 10).
#[test]
#[ignore = "a finer sweep of the elastica, ~30 s in debug: cargo test -p fem-elements --test it -- --ignored"]
fn elastica_sweep_with_a_fine_mesh() {
    for alpha in [0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.5, 10.0] {
        let exact = elastica(alpha);
        let e = max_error(fe_tip(alpha, 128, 10), exact);
        assert!(e < 1.5e-5, "α = {alpha}: error {e}");
    }
}

#[test]
fn an_end_moment_of_2_pi_ei_over_l_rolls_the_cantilever_into_a_circle() {
    let n = 40;
    let beams = cantilever(n);
    let m = 2.0 * std::f64::consts::PI;
    let settings = NonlinearSettings { steps: 20, ..Default::default() };
    let (map, sol) = solve(&beams, &[((n, DofKind::Rz), m)], settings);
    let u = sol.unwrap().displacements;
    let at = |node: usize, k| u[map.index(dof(node, k)).unwrap()];
    // Pure bending: N = 0, every element bent alike, the nodes a closed regular polygon of
    // side L/n; the tip returns to the root (to the solver's tolerance) with rotation 2π.
    let h = 1.0 / n as f64;
    assert!((1.0 + at(n, DofKind::Ux)).abs() < 1e-9, "tip x = {}", 1.0 + at(n, DofKind::Ux));
    assert!(at(n, DofKind::Uy).abs() < 1e-9, "tip y = {}", at(n, DofKind::Uy));
    assert!((at(n, DofKind::Rz) - m).abs() < 1e-9, "tip rotation {}", at(n, DofKind::Rz));
    // Every node on the polygon's circumcircle, radius h / (2 sin(π/n)) about (0, R): within
    // 1e-9; that radius tends to the continuum's L/2π as n grows (here 1e-3 relative).
    let r = h / (2.0 * (std::f64::consts::PI / n as f64).sin());
    for node in 0..=n {
        let (x, y) = (node as f64 * h + at(node, DofKind::Ux), at(node, DofKind::Uy));
        assert!((x.hypot(y - r) - r).abs() < 1e-9, "node {node} off the circle");
    }
    assert!((r / (1.0 / m) - 1.0).abs() < 1.1e-3);
}

#[test]
fn at_small_loads_the_nonlinear_solution_is_the_linear_one() {
    let n = 8;
    let beams = cantilever(n);
    let p = 1e-5;
    let (map, sol) = solve(&beams, &[((n, DofKind::Uy), p), ((n, DofKind::Rz), p / 3.0)], NonlinearSettings::default());
    let nonlinear = sol.unwrap().displacements;
    let asm = Assembler::try_new(&map, &beams).unwrap();
    let k = asm.assemble(&beams, MatrixKind::Stiffness).unwrap();
    let fixed: Vec<Dof> = CLAMP.iter().map(|&k| dof(0, k)).collect();
    let mut f = vec![0.0; map.len()];
    f[map.index(dof(n, DofKind::Uy)).unwrap()] = p;
    f[map.index(dof(n, DofKind::Rz)).unwrap()] = p / 3.0;
    let mut linear = StaticSolver::try_new(&map, asm.pattern().clone(), &fixed, ConstraintMethod::Elimination).unwrap();
    let linear = linear.solve(&k, &f, &[0.0; 3]).unwrap().displacements;
    let scale = linear.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // The largest nonlinear term is the shortening along the axis, second order: u_x ≈
    // (3/5) u_y²/L at the tip, with u_y ≈ αL/3 (α = PL²/EI = 1e-5), i.e. about 0.2 α times the
    // linear deflection; 0.3 α bounds it. The transverse terms are O(α²) relative.
    let alpha = p;
    for (i, (a, b)) in nonlinear.iter().zip(&linear).enumerate() {
        assert!((a - b).abs() <= 0.3 * alpha * scale, "DOF {i}: nonlinear {a}, linear {b}");
        if map.dofs()[i].kind != DofKind::Ux {
            assert!((a - b).abs() <= 1e-8 * scale, "DOF {i}: nonlinear {a}, linear {b}");
        }
    }
}

/// The von Mises truss: bars from (∓a, 0) to the apex (0, h), axial stiffness EA, apex pushed
/// down by w. Closed form (engineering strain, as the corotational bar): bar length
/// L(w) = √(a² + (h − w)²), force P(w) = 2 EA (L₀ − L)/L₀ · (h − w)/L.
struct VonMises {
    a: f64,
    h: f64,
    ea: f64,
}

impl VonMises {
    fn load(&self, w: f64) -> f64 {
        let l0 = self.a.hypot(self.h);
        let l = self.a.hypot(self.h - w);
        2.0 * self.ea * (l0 - l) / l0 * (self.h - w) / l
    }

    /// Node 0 the apex, 1 and 2 the supports.
    fn bars(&self) -> Vec<CorotationalBar> {
        let l0 = self.a.hypot(self.h);
        [(1, -self.a), (2, self.a)]
            .iter()
            .map(|&(support, x)| {
                let dir = [-x, self.h, 0.0];
                let link =
                    AxialLink::try_new(FrameDim::Plane, LinkKind::Bar, NodeId(support), NodeId(0), dir, self.ea / l0)
                        .unwrap();
                CorotationalBar::try_from_link(&link, l0).unwrap()
            })
            .collect()
    }

    fn solve(&self, load: f64, settings: NonlinearSettings) -> (DofMap, Result<NonlinearSolution, CoreError>) {
        let bars = self.bars();
        let map = DofMap::from_elements(&bars);
        let asm = Assembler::try_new(&map, &bars).unwrap();
        let fixed: Vec<Dof> = [1, 2].iter().flat_map(|&n| [dof(n, DofKind::Ux), dof(n, DofKind::Uy)]).collect();
        let mut f = vec![0.0; map.len()];
        f[map.index(dof(0, DofKind::Uy)).unwrap()] = -load;
        let mut solver = NonlinearSolver::try_new(&map, &asm, &bars, &fixed, settings).unwrap();
        let sol = solver.solve(&asm, &bars, &f, &[0.0; 4], &mut |_, _| ());
        (map, sol)
    }
}

#[test]
fn von_mises_truss_snaps_through_under_displacement_control() {
    let truss = VonMises { a: 1.0, h: 0.2, ea: 1e4 };
    let bars = truss.bars();
    let map = DofMap::from_elements(&bars);
    let apex = map.index(dof(0, DofKind::Uy)).unwrap();
    // Down to w = 2.5 h: up over the limit point, through the flat position (P = 0 at w = h),
    // the negative branch, back to zero force at the mirror image (w = 2h) and beyond.
    let control = Control::Displacement { dof: apex, target: -2.5 * truss.h };
    let (_, sol) = truss.solve(1.0, NonlinearSettings { steps: 25, control, ..Default::default() });
    let sol = sol.unwrap();
    assert_eq!(sol.steps.len(), 25);
    let scale = truss.load(truss.h * (1.0 - 1.0 / 3f64.sqrt()));
    for step in &sol.steps {
        let w = 2.5 * truss.h * step.path;
        // λ is the load in N (a 1 N reference): the closed form to the Newton tolerance.
        assert!(
            (step.load_factor - truss.load(w)).abs() < 1e-7 * scale,
            "w = {w}: {} vs {}",
            step.load_factor,
            truss.load(w)
        );
    }
    assert!(sol.steps.iter().any(|s| s.load_factor < -0.5 * scale), "the negative branch was not followed");
    assert!(sol.displacements[map.index(dof(0, DofKind::Ux)).unwrap()].abs() < 1e-12, "symmetry");
}

#[test]
fn under_load_control_the_truss_stops_at_its_limit_point_and_says_where() {
    let truss = VonMises { a: 1.0, h: 0.2, ea: 1e4 };
    // The limit load by golden-section search on the closed form.
    let (mut lo, mut hi) = (0.0, truss.h);
    for _ in 0..100 {
        let (m1, m2) = (lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo));
        if truss.load(m1) < truss.load(m2) { lo = m1 } else { hi = m2 }
    }
    let peak = truss.load(0.5 * (lo + hi));
    let applied = 1.5 * peak;
    match truss.solve(applied, NonlinearSettings::default()).1 {
        Err(CoreError::NoConvergence { load_factor, cuts, .. }) => {
            assert_eq!(cuts, 10);
            // The last converged load is below the limit and within the last cut step of it
            // (a step of 1/10 halved 10 times: 1.5e-4 of the applied load, with margin).
            assert!(load_factor * applied <= peak, "{load_factor}");
            assert!(load_factor * applied > peak * (1.0 - 2e-3), "{} vs peak {peak}", load_factor * applied);
        }
        other => panic!("expected NoConvergence, got {other:?}"),
    }
}
