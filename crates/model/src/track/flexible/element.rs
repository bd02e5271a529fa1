//! The two-node Rayleigh-Timoshenko beam element free of shear locking
//! (TRACK.md section 1.1).
//!
//! Interdependent interpolation after Friedman and Kosmatka, "An improved
//! two-node Timoshenko beam finite element", Computers & Structures 47 (1993)
//! 473-481: the deflection `w` is interpolated with cubic and the section
//! rotation `theta` with quadratic polynomials, both chosen so that they
//! solve the homogeneous static Timoshenko equations exactly. The element is
//! therefore exact for static end loads (no shear locking, whatever the
//! slenderness), and reduces to the Hermite cubic Euler-Bernoulli element as
//! the shear parameter
//!
//! `phi = 12 EI / (kappa G A l^2)`
//!
//! goes to zero. The shear strain `gamma = dw/dx - theta` is constant over
//! the element.
//!
//! Nodal degrees of freedom, in this order: `q_e = [w_1, theta_1, w_2,
//! theta_2]` (deflection \[m\], positive up; rotation \[rad\], positive
//! counter-clockwise, i.e. `theta = dw/dx` for a beam without shear). Local
//! coordinate `s` \[m\] runs from 0 at node 1 to `l` at node 2.

/// Gauss-Legendre points on [-1, 1] (4 points: exact up to degree 7, which
/// covers every product of the shape functions used here: degree 6 for the
/// translational mass).
const GAUSS_POINTS: [f64; 4] = [
    -0.861_136_311_594_052_6,
    -0.339_981_043_584_856_3,
    0.339_981_043_584_856_3,
    0.861_136_311_594_052_6,
];
/// Weights of [`GAUSS_POINTS`].
const GAUSS_WEIGHTS: [f64; 4] = [
    0.347_854_845_137_453_8,
    0.652_145_154_862_546_2,
    0.652_145_154_862_546_2,
    0.347_854_845_137_453_8,
];

/// A 4 x 4 element matrix, row-major: `m[i][j]` couples local DOF `i`
/// (equation) with local DOF `j` (unknown), in the order of `q_e`.
pub type ElementMatrix = [[f64; 4]; 4];

/// The rail's cross-section properties per metre of beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Bending stiffness EI [N m^2] (60E1: 6.3804e6).
    pub bending_stiffness: f64,
    /// Shear stiffness kappa G A \[N\] (60E1: 2.4851e8). `f64::INFINITY`
    /// gives the shear-rigid (Euler-Bernoulli or Rayleigh) beam, `phi = 0`.
    pub shear_stiffness: f64,
    /// Mass per metre m_r = rho A [kg/m] (60E1: 60.21).
    pub mass_per_length: f64,
    /// Rotary inertia per metre rho I [kg m] (60E1: 0.23851). Zero gives
    /// the beam without rotary inertia (Euler-Bernoulli or shear beam).
    pub rotary_inertia: f64,
}

impl BeamSection {
    /// The section from material and geometry: Young's modulus `e` E \[Pa\],
    /// shear modulus `g` G \[Pa\], shear coefficient `kappa` [-], density
    /// `rho` [kg/m^3], second moment of area `i` I [m^4], area `a` A [m^2].
    #[must_use]
    pub fn from_material(e: f64, g: f64, kappa: f64, rho: f64, i: f64, a: f64) -> Self {
        Self {
            bending_stiffness: e * i,
            shear_stiffness: kappa * g * a,
            mass_per_length: rho * a,
            rotary_inertia: rho * i,
        }
    }

    /// The same section made rigid in shear (`kappa G A -> infinity`, `phi = 0`).
    #[must_use]
    pub fn shear_rigid(self) -> Self {
        Self {
            shear_stiffness: f64::INFINITY,
            ..self
        }
    }

    /// The same section without rotary inertia (`rho I = 0`).
    #[must_use]
    pub fn without_rotary_inertia(self) -> Self {
        Self {
            rotary_inertia: 0.0,
            ..self
        }
    }
}

/// One two-node Rayleigh-Timoshenko element of length `l`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamElement {
    section: BeamSection,
    length: f64,
    phi: f64,
}

impl BeamElement {
    /// An element of length `length` l \[m\] (> 0; the caller validates it)
    /// with the section `section`.
    #[must_use]
    pub fn new(section: BeamSection, length: f64) -> Self {
        let phi = 12.0 * section.bending_stiffness / (section.shear_stiffness * length * length);
        Self {
            section,
            length,
            phi,
        }
    }

    /// The element's length l \[m\].
    #[must_use]
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The section.
    #[must_use]
    pub fn section(&self) -> BeamSection {
        self.section
    }

    /// The shear parameter `phi = 12 EI / (kappa G A l^2)` [-] (0 for a
    /// shear-rigid section).
    #[must_use]
    pub fn shear_parameter(&self) -> f64 {
        self.phi
    }

    /// Deflection shape functions `N(s)` [-, m, -, m] at local coordinate
    /// `s` \[m\] in `[0, l]`: the deflection inside the element is
    /// `w(s) = N(s)^T q_e` (TRACK.md 1.4: `w_c = N(x_w)^T q_e`). The same
    /// vector gives the consistent nodal loads of a point force `F` at `s`:
    /// `f_e = N(s) F`.
    #[must_use]
    pub fn deflection_shape(&self, s: f64) -> [f64; 4] {
        let (l, p) = (self.length, self.phi);
        let x = s / l;
        let (x2, x3) = (x * x, x * x * x);
        let c = 1.0 / (1.0 + p);
        [
            c * (2.0 * x3 - 3.0 * x2 - p * x + 1.0 + p),
            c * l * (x3 - (2.0 + 0.5 * p) * x2 + (1.0 + 0.5 * p) * x),
            -c * (2.0 * x3 - 3.0 * x2 - p * x),
            c * l * (x3 - (1.0 - 0.5 * p) * x2 - 0.5 * p * x),
        ]
    }

    /// Slopes `dN/dx (s)` [1/m, -, 1/m, -] of the deflection shape
    /// functions: `dw/dx (s) = dN/dx(s)^T q_e` (the convective term
    /// `v dN/dx^T q_e` of the contact velocity, TRACK.md 1.4).
    #[must_use]
    pub fn deflection_shape_slope(&self, s: f64) -> [f64; 4] {
        let (l, p) = (self.length, self.phi);
        let x = s / l;
        let x2 = x * x;
        let c = 1.0 / (1.0 + p);
        [
            c / l * (6.0 * x2 - 6.0 * x - p),
            c * (3.0 * x2 - (4.0 + p) * x + 1.0 + 0.5 * p),
            -c / l * (6.0 * x2 - 6.0 * x - p),
            c * (3.0 * x2 - (2.0 - p) * x - 0.5 * p),
        ]
    }

    /// Rotation shape functions `N_theta(s)` [1/m, -, 1/m, -]: the section
    /// rotation inside the element is `theta(s) = N_theta(s)^T q_e`.
    #[must_use]
    pub fn rotation_shape(&self, s: f64) -> [f64; 4] {
        let (l, p) = (self.length, self.phi);
        let x = s / l;
        let x2 = x * x;
        let c = 1.0 / (1.0 + p);
        [
            6.0 * c / l * (x2 - x),
            c * (3.0 * x2 - (4.0 + p) * x + 1.0 + p),
            -6.0 * c / l * (x2 - x),
            c * (3.0 * x2 - (2.0 - p) * x),
        ]
    }

    /// Slopes `dN_theta/dx (s)` [1/m^2, 1/m, 1/m^2, 1/m]: the curvature is
    /// `dtheta/dx = dN_theta/dx^T q_e`.
    #[must_use]
    pub fn rotation_shape_slope(&self, s: f64) -> [f64; 4] {
        let (l, p) = (self.length, self.phi);
        let x = s / l;
        let c = 1.0 / (1.0 + p);
        [
            6.0 * c / (l * l) * (2.0 * x - 1.0),
            c / l * (6.0 * x - 4.0 - p),
            -6.0 * c / (l * l) * (2.0 * x - 1.0),
            c / l * (6.0 * x - 2.0 + p),
        ]
    }

    /// The element stiffness matrix [N/m, N, N m] of bending and shear,
    /// `K_e = int (EI N_theta'^T N_theta' + kappa G A B_g^T B_g) ds` with the
    /// shear strain `gamma = B_g q_e = (N' - N_theta) q_e`, in closed form:
    ///
    /// `EI / ((1 + phi) l^3) [[12, 6l, -12, 6l], [6l, (4 + phi) l^2, -6l,
    /// (2 - phi) l^2], [-12, -6l, 12, -6l], [6l, (2 - phi) l^2, -6l, (4 + phi) l^2]]`.
    #[must_use]
    pub fn stiffness(&self) -> ElementMatrix {
        let (l, p) = (self.length, self.phi);
        let c = self.section.bending_stiffness / ((1.0 + p) * l * l * l);
        let (a, b, d, e) = (
            12.0 * c,
            6.0 * l * c,
            (4.0 + p) * l * l * c,
            (2.0 - p) * l * l * c,
        );
        [[a, b, -a, b], [b, d, -b, e], [-a, -b, a, -b], [b, e, -b, d]]
    }

    /// The consistent translational mass `m_r int N^T N ds` [kg, kg m, kg m^2].
    #[must_use]
    pub fn translational_mass(&self) -> ElementMatrix {
        self.integrate(|s| self.deflection_shape(s), self.section.mass_per_length)
    }

    /// The consistent rotary-inertia mass `rho I int N_theta^T N_theta ds`
    /// [kg, kg m, kg m^2].
    #[must_use]
    pub fn rotary_mass(&self) -> ElementMatrix {
        self.integrate(|s| self.rotation_shape(s), self.section.rotary_inertia)
    }

    /// The consistent mass matrix including rotary inertia, the sum of
    /// [`translational_mass`](Self::translational_mass) and
    /// [`rotary_mass`](Self::rotary_mass) (both from the element's own
    /// interdependent shape functions, integrated exactly).
    #[must_use]
    pub fn mass(&self) -> ElementMatrix {
        let t = self.translational_mass();
        let r = self.rotary_mass();
        let mut m = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                m[i][j] = t[i][j] + r[i][j];
            }
        }
        m
    }

    /// The consistent stiffness of a continuous (Winkler) foundation of
    /// modulus `modulus` k_f [N/m^2] under the element, `k_f int N^T N ds`.
    /// The same form with a damping per metre c_f [N s/m^2] gives the
    /// foundation's damping matrix.
    #[must_use]
    pub fn foundation_stiffness(&self, modulus: f64) -> ElementMatrix {
        self.integrate(|s| self.deflection_shape(s), modulus)
    }

    /// `scale int_0^l f(s) f(s)^T ds` by 4-point Gauss-Legendre quadrature
    /// (exact for polynomials up to degree 7).
    fn integrate(&self, f: impl Fn(f64) -> [f64; 4], scale: f64) -> ElementMatrix {
        let half = 0.5 * self.length;
        let mut m = [[0.0; 4]; 4];
        for (g, wg) in GAUSS_POINTS.iter().zip(GAUSS_WEIGHTS) {
            let n = f(half * (1.0 + g));
            let w = wg * half * scale;
            for i in 0..4 {
                for j in 0..4 {
                    m[i][j] += w * n[i] * n[j];
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 60E1 rail (TRACK.md section 3).
    fn rail() -> BeamSection {
        BeamSection::from_material(210e9, 81e9, 0.4, 7850.0, 3038.3e-8, 76.70e-4)
    }

    fn quad_form(m: &ElementMatrix, a: &[f64; 4], b: &[f64; 4]) -> f64 {
        let mut s = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                s += a[i] * m[i][j] * b[j];
            }
        }
        s
    }

    /// The derived values of TRACK.md section 3 (EI, kappa G A, rho I), to
    /// the digits printed there.
    #[test]
    fn section_reproduces_track_md_derived_values() {
        let s = rail();
        assert!((s.bending_stiffness / 6.3804e6 - 1.0).abs() < 1e-4);
        assert!((s.shear_stiffness / 2.4851e8 - 1.0).abs() < 1e-4);
        assert!((s.rotary_inertia / 0.23851 - 1.0).abs() < 1e-4);
        assert!((s.mass_per_length / 60.21 - 1.0).abs() < 1e-3);
    }

    /// A cantilever of `n` elements under an end load P: the
    /// interdependent element is exact for static end loads, so the tip
    /// deflection is `P L^3 / (3 EI) + P L / (kappa G A)` to round-off for
    /// any mesh, stocky or slender. Catches: the shear term phi dropped
    /// (misses the shear part, 13 % at L = 0.3 m), shear locking (a
    /// linear-interpolation element would be far too stiff at L = 3 m).
    #[test]
    fn cantilever_tip_deflection_is_exact_with_shear() {
        let s = rail();
        for &(length, n) in &[(0.3, 1usize), (0.3, 3), (3.0, 1), (3.0, 7)] {
            let le = length / n as f64;
            let e = BeamElement::new(s, le);
            let k = e.stiffness();
            // Node 0 clamped: unknowns are nodes 1..=n, 2 each.
            let dim = 2 * n;
            let mut kg = nalgebra::DMatrix::<f64>::zeros(dim, dim);
            for el in 0..n {
                for (a, row) in k.iter().enumerate() {
                    for (b, kab) in row.iter().enumerate() {
                        let ga = (2 * el + a).checked_sub(2);
                        let gb = (2 * el + b).checked_sub(2);
                        if let (Some(ga), Some(gb)) = (ga, gb) {
                            kg[(ga, gb)] += kab;
                        }
                    }
                }
            }
            let p = 1.0e5;
            let mut f = nalgebra::DVector::<f64>::zeros(dim);
            f[dim - 2] = p;
            let q = kg.lu().solve(&f).unwrap();
            let exact =
                p * length.powi(3) / (3.0 * s.bending_stiffness) + p * length / s.shear_stiffness;
            assert!(
                (q[dim - 2] / exact - 1.0).abs() < 1e-10,
                "L = {length}, n = {n}: {} vs {exact}",
                q[dim - 2]
            );
            // Tip rotation P L^2 / (2 EI): shear does not rotate the section.
            let rot = p * length * length / (2.0 * s.bending_stiffness);
            assert!((q[dim - 1] / rot - 1.0).abs() < 1e-10);
        }
    }

    /// The closed-form stiffness equals the strain energy integral of the
    /// element's own shape functions (bending + constant shear strain), so
    /// the shape functions used by the moving contact are the ones the
    /// stiffness was built from. Tolerance: round-off of a 4-point Gauss
    /// sum, 1e-12 of the largest entry.
    #[test]
    fn stiffness_is_the_energy_of_the_shape_functions() {
        let s = rail();
        for &l in &[0.06, 0.6] {
            let e = BeamElement::new(s, l);
            let k = e.stiffness();
            let mut kq = [[0.0; 4]; 4];
            let half = 0.5 * l;
            for (g, wg) in GAUSS_POINTS.iter().zip(GAUSS_WEIGHTS) {
                let x = half * (1.0 + g);
                let curv = e.rotation_shape_slope(x);
                let slope = e.deflection_shape_slope(x);
                let rot = e.rotation_shape(x);
                let gamma: Vec<f64> = (0..4).map(|i| slope[i] - rot[i]).collect();
                for i in 0..4 {
                    for j in 0..4 {
                        kq[i][j] += wg
                            * half
                            * (s.bending_stiffness * curv[i] * curv[j]
                                + s.shear_stiffness * gamma[i] * gamma[j]);
                    }
                }
            }
            let scale = k[0][0];
            for i in 0..4 {
                for j in 0..4 {
                    assert!((k[i][j] - kq[i][j]).abs() < 1e-12 * scale.max(k[1][1]));
                }
            }
            // The shear strain is constant over the element.
            let g0: Vec<f64> = (0..4)
                .map(|i| e.deflection_shape_slope(0.0)[i] - e.rotation_shape(0.0)[i])
                .collect();
            let g1: Vec<f64> = (0..4)
                .map(|i| e.deflection_shape_slope(0.7 * l)[i] - e.rotation_shape(0.7 * l)[i])
                .collect();
            for i in 0..4 {
                assert!((g0[i] - g1[i]).abs() < 1e-12 * (1.0 + g0[i].abs()));
            }
        }
    }

    /// Rigid-body translation and rotation store no strain energy.
    #[test]
    fn rigid_body_modes_have_zero_stiffness_energy() {
        let e = BeamElement::new(rail(), 0.06);
        let k = e.stiffness();
        let l = e.length();
        let translation = [1.0, 0.0, 1.0, 0.0];
        let rotation = [-0.5 * l, 1.0, 0.5 * l, 1.0];
        let bend = [0.0, 1.0, 0.0, -1.0];
        let reference = quad_form(&k, &bend, &bend);
        assert!(reference > 0.0);
        for q in [translation, rotation] {
            for row in &k {
                let f: f64 = row.iter().zip(&q).map(|(kij, qj)| kij * qj).sum();
                assert!(f.abs() < 1e-12 * reference, "K q = {f}");
            }
        }
    }

    /// Shape functions interpolate the nodal values and give a rigid
    /// motion exactly (w = a + b x with theta = b).
    #[test]
    fn shape_functions_interpolate_nodes_and_rigid_motion() {
        let e = BeamElement::new(rail(), 0.06);
        let l = e.length();
        let n0 = e.deflection_shape(0.0);
        let n1 = e.deflection_shape(l);
        assert!((n0[0] - 1.0).abs() < 1e-15 && n0[1].abs() < 1e-15);
        assert!(n0[2].abs() < 1e-15 && n0[3].abs() < 1e-15);
        assert!((n1[2] - 1.0).abs() < 1e-15 && n1[0].abs() < 1e-15);
        let r0 = e.rotation_shape(0.0);
        let r1 = e.rotation_shape(l);
        assert!((r0[1] - 1.0).abs() < 1e-15 && (r1[3] - 1.0).abs() < 1e-15);
        let (a, b) = (2e-3, -0.01);
        let q = [a, b, a + b * l, b];
        for &s in &[0.0, 0.013, 0.031, 0.06] {
            let n = e.deflection_shape(s);
            let w: f64 = (0..4).map(|i| n[i] * q[i]).sum();
            assert!((w - (a + b * s)).abs() < 1e-15);
            let dn = e.deflection_shape_slope(s);
            let dw: f64 = (0..4).map(|i| dn[i] * q[i]).sum();
            assert!((dw - b).abs() < 1e-14);
        }
        // The slope functions are the derivatives of the shape functions
        // (central differences, step 1e-6 m: error ~1e-10 relative).
        let h = 1e-6;
        for &s in &[0.01, 0.037] {
            let (np, nm) = (e.deflection_shape(s + h), e.deflection_shape(s - h));
            let (rp, rm) = (e.rotation_shape(s + h), e.rotation_shape(s - h));
            let dn = e.deflection_shape_slope(s);
            let dr = e.rotation_shape_slope(s);
            for i in 0..4 {
                assert!(((np[i] - nm[i]) / (2.0 * h) - dn[i]).abs() < 1e-7);
                assert!(((rp[i] - rm[i]) / (2.0 * h) - dr[i]).abs() < 1e-5);
            }
        }
    }

    /// The consistent mass gives the element's total mass `m_r l` in
    /// translation, and `m_r l^3 / 12 + rho I l` in a rigid rotation about
    /// its centre (translational plus rotary inertia). Catches: rotary
    /// inertia dropped (the rho I l term), a lumped mass (which gives
    /// m_r l^3 / 4 for the rotation instead of m_r l^3 / 12).
    #[test]
    fn mass_reproduces_total_mass_and_rotary_inertia() {
        let s = rail();
        let e = BeamElement::new(s, 0.06);
        let l = e.length();
        let m = e.mass();
        let translation = [1.0, 0.0, 1.0, 0.0];
        let total = quad_form(&m, &translation, &translation);
        assert!((total / (s.mass_per_length * l) - 1.0).abs() < 1e-13);
        let rotation = [-0.5 * l, 1.0, 0.5 * l, 1.0];
        let inertia = quad_form(&m, &rotation, &rotation);
        let exact = s.mass_per_length * l.powi(3) / 12.0 + s.rotary_inertia * l;
        assert!(
            (inertia / exact - 1.0).abs() < 1e-13,
            "{inertia} vs {exact}"
        );
        // Symmetric.
        for i in 0..4 {
            for j in 0..4 {
                assert!((m[i][j] - m[j][i]).abs() < 1e-15 * m[0][0]);
            }
        }
        // Shear-rigid limit: the classical Hermite consistent mass 156/420 m l.
        let eb = BeamElement::new(s.shear_rigid(), l).translational_mass();
        assert!((eb[0][0] / (156.0 / 420.0 * s.mass_per_length * l) - 1.0).abs() < 1e-13);
        assert!((eb[0][2] / (54.0 / 420.0 * s.mass_per_length * l) - 1.0).abs() < 1e-13);
    }
}
