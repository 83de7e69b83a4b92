//! Property tests over random beam-and-spring chains: the assembled stiffness is symmetric
//! positive semi-definite with the rigid-body modes in its null space, the numbering is one-to-one,
//! and the penalty and elimination strategies agree.

use fem_core::{Assembler, ConstraintMethod, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolver};
use fem_elements::{EulerBernoulliBeam, Spring};
use proptest::prelude::*;

/// A beam chain along x with random lengths and rigidities, plus springs between random pairs of
/// its nodes' Uy DOFs.
fn chain(lengths: &[f64], rigidities: &[f64], springs: &[(usize, usize, f64)]) -> Vec<Box<dyn Element>> {
    let mut out: Vec<Box<dyn Element>> = Vec::new();
    for (i, (&l, &ei)) in lengths.iter().zip(rigidities).enumerate() {
        out.push(Box::new(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), l, ei, 1.0).unwrap()));
    }
    let n = lengths.len() + 1;
    for &(a, b, k) in springs {
        let (a, b) = (a % n, b % n);
        if a != b {
            let uy = |i| Dof::new(NodeId(i), DofKind::Uy);
            out.push(Box::new(Spring::try_new(uy(a), uy(b), k).unwrap()));
        }
    }
    out
}

/// Element lengths (m), flexural rigidities (N·m²) and springs (node, node, stiffness N/m).
type Chain = (Vec<f64>, Vec<f64>, Vec<(usize, usize, f64)>);

fn strategy() -> impl Strategy<Value = Chain> {
    (1usize..8).prop_flat_map(|n| {
        (
            prop::collection::vec(0.05f64..2.0, n),
            prop::collection::vec(0.5f64..5.0, n),
            prop::collection::vec((0usize..9, 0usize..9, 0.1f64..10.0), 0..4),
        )
    })
}

proptest! {
    #[test]
    fn stiffness_is_symmetric_psd_with_rigid_body_null_space((lengths, rigidities, _springs) in strategy()) {
        // Transverse springs resist a rigid rotation, so the null-space check uses beams only.
        let elements = chain(&lengths, &rigidities, &[]);
        let map = DofMap::from_elements(&elements);
        // One-to-one numbering.
        for (i, &d) in map.dofs().iter().enumerate() {
            prop_assert_eq!(map.index(d), Some(i));
        }
        let asm = Assembler::try_new(&map, &elements).unwrap();
        let k = asm.assemble(&elements, MatrixKind::Stiffness).unwrap();
        prop_assert!(asm.pattern().is_symmetric(&k));
        let x: Vec<f64> = std::iter::once(0.0).chain(lengths.iter().scan(0.0, |s, l| { *s += l; Some(*s) })).collect();
        let dense = asm.pattern().to_dense(&k);
        let scale = k.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for mode in [|_: f64| (1.0, 0.0), |x: f64| (x, 1.0)] {
            let v: Vec<f64> = map.dofs().iter().map(|d| {
                let (u, t) = mode(x[d.node.0]);
                if d.kind == DofKind::Uy { u } else { t }
            }).collect();
            for row in &dense {
                let r: f64 = row.iter().zip(&v).map(|(a, b)| a * b).sum();
                // Rounding of sums of entries up to `scale` times coordinates up to ~15.
                prop_assert!(r.abs() <= 1e-11 * scale, "residual {}", r);
            }
        }
        // Positive semi-definite: vᵀKv ≥ 0 for a few deterministic pseudo-random vectors.
        for seed in 1..6u64 {
            let v: Vec<f64> = (0..map.len()).map(|i| (((i as u64 + 1) * seed * 2654435761) % 1000) as f64 / 500.0 - 1.0).collect();
            let energy: f64 = dense.iter().zip(&v).map(|(row, vi)| vi * row.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>()).sum();
            prop_assert!(energy >= -1e-10 * scale, "energy {}", energy);
        }
    }

    #[test]
    fn penalty_and_elimination_agree((lengths, rigidities, springs) in strategy(), tip in -1.0f64..1.0, rot in -0.5f64..0.5) {
        // Clamp node 0 (Uy = 0, Rz = rot) and prescribe the tip deflection: always a stable system.
        let elements = chain(&lengths, &rigidities, &springs);
        let map = DofMap::from_elements(&elements);
        let asm = Assembler::try_new(&map, &elements).unwrap();
        let k = asm.assemble(&elements, MatrixKind::Stiffness).unwrap();
        let n = lengths.len();
        let fixed = [Dof::new(NodeId(0), DofKind::Uy), Dof::new(NodeId(0), DofKind::Rz), Dof::new(NodeId(n), DofKind::Uy)];
        let prescribed = [0.0, rot, tip];
        let f = vec![0.0; map.len()];
        let scale = k.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let beta = 1e10 * scale;
        let mut e = StaticSolver::try_new(&map, asm.pattern().clone(), &fixed, ConstraintMethod::Elimination).unwrap();
        let mut p = StaticSolver::try_new(&map, asm.pattern().clone(), &fixed, ConstraintMethod::Penalty { beta }).unwrap();
        let se = e.solve(&k, &f, &prescribed).unwrap();
        let sp = p.solve(&k, &f, &prescribed).unwrap();
        let umax = se.displacements.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-3);
        // Penalty error ~ scale/β = 1e-10 times the condition number of the chain (≤ ~1e4 here).
        for (a, b) in se.displacements.iter().zip(&sp.displacements) {
            prop_assert!((a - b).abs() <= 1e-5 * umax, "{} vs {}", a, b);
        }
        let rmax = se.reactions.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-9 * scale);
        for (a, b) in se.reactions.iter().zip(&sp.reactions) {
            prop_assert!((a - b).abs() <= 1e-5 * rmax, "{} vs {}", a, b);
        }
        // Elimination satisfies the constraints exactly.
        for (d, v) in fixed.iter().zip(prescribed) {
            prop_assert_eq!(se.displacements[map.index(*d).unwrap()], v);
        }
    }
}
