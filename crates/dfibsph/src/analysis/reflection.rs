//! Incident and reflected waves from two wave gauges: the two-gauge method of Goda &
//! Suzuki (1976), per frequency component.
//!
//! Along a line with the two gauges at `x1` and `x2 = x1 + spacing`, the elevation is
//! taken as two linear wave trains of each frequency, one travelling from gauge 1
//! towards gauge 2 (the "incident" wave) and one the other way (the "reflected" wave):
//!
//!   eta(x, t) = Re[(I e^{-ik(x - x1)} + R e^{ik(x - x1)}) e^{i omega t}],
//!
//! with k from the linear dispersion relation ([`super::waves`]). The complex amplitude
//! of each gauge record at omega, Z = a - i b for a record a cos(omega t) + b sin(omega t),
//! gives Z1 = I + R and Z2 = I e^{-ik s} + R e^{ik s} (s the spacing), so
//!
//!   I = (Z1 e^{iks} - Z2) / (2i sin ks),   R = (Z2 - Z1 e^{-iks}) / (2i sin ks).
//!
//! The solution is singular where the spacing is a whole number of half wavelengths
//! (sin ks = 0); like Goda & Suzuki a component is used only where s/L lies at least
//! [`MIN_SPACING_FRACTION`] from every multiple of 1/2 (0.05 <= s/L <= 0.45 in the first
//! band), where the error of a measured amplitude is amplified at most 1/sin(0.1 pi) =
//! 3.2 times.
//!
//! The method takes k from linear theory. A wave train whose wavenumber k' differs from
//! it (numerical dispersion of a coarse run, say) reads as reflection even where there
//! is none: a lone incident wave gives K_r = |sin((k - k') s/2)| / |sin((k + k') s/2)|,
//! 0.08 for k' = 0.9 k at s = L/4. Each component therefore also gives the wavenumber
//! the phase difference between the gauges implies, -arg(Z2/Z1)/s, over the linear one
//! (`Component::apparent_k_over_linear`): the lone incident wave's k'/k.
//!
//! The components are the Fourier coefficients at the frequencies j / Tw of a window of
//! Tw = a whole number of forcing periods, so every harmonic of the forcing lies on one;
//! they are integrals of the piecewise-linear interpolant of the samples
//! ([`super::first_harmonic`]), so uneven sampling is fine and the components of a
//! record that is exactly a sum of such waves are recovered exactly.

use super::first_harmonic;
use super::waves::LinearWave;
use std::f64::consts::TAU;

/// A component is used only where the gauge spacing over its wavelength lies at least
/// this far from every multiple of 1/2 (Goda & Suzuki's 0.05 <= s/L <= 0.45).
pub const MIN_SPACING_FRACTION: f64 = 0.05;
/// The band of the energy-weighted reflection coefficient: components up to this many
/// times the forcing frequency.
pub const BAND_MAX_F_OVER_F0: f64 = 3.0;

/// Incident and reflected amplitude of one frequency component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    /// Frequency over the forcing frequency.
    pub f_over_f0: f64,
    /// Spacing over the component's wavelength.
    pub spacing_over_wavelength: f64,
    /// Amplitudes (half the wave heights) of the incident and reflected waves.
    pub incident: f64,
    pub reflected: f64,
    /// Phase of the reflected wave relative to the incident one at gauge 1 (radians):
    /// arg(R / I).
    pub phase: f64,
    /// Whether the spacing is in the valid band ([`MIN_SPACING_FRACTION`]).
    pub valid: bool,
    /// The wavenumber the phase lag from gauge 1 to gauge 2 implies, over the linear one
    /// (the branch nearest the linear k s): k'/k for a lone incident wave of k'.
    pub apparent_k_over_linear: f64,
}

impl Component {
    /// K_r = H_r / H_i of the component.
    pub fn coefficient(&self) -> f64 {
        self.reflected / self.incident
    }
}

/// The two-gauge separation of one pair of records.
#[derive(Debug, Clone, PartialEq)]
pub struct Separation {
    /// Every component from f0 / n (n the periods in the window) up to
    /// [`BAND_MAX_F_OVER_F0`] f0, valid or not.
    pub components: Vec<Component>,
    /// Number of whole forcing periods in the window.
    pub periods: usize,
}

impl Separation {
    /// The component at the forcing frequency, if its spacing is valid.
    pub fn at_forcing(&self) -> Option<&Component> {
        self.components
            .iter()
            .find(|c| (c.f_over_f0 - 1.0).abs() < 1e-9)
            .filter(|c| c.valid)
    }

    /// K_r at the forcing frequency (NaN where its spacing is not valid).
    pub fn kr_forcing(&self) -> f64 {
        self.at_forcing().map_or(f64::NAN, Component::coefficient)
    }

    /// Energy-weighted K_r over the valid components of the band:
    /// sqrt(sum a_r^2 / sum a_i^2); NaN if no component is valid or none has energy.
    pub fn kr_band(&self) -> f64 {
        let (r, i) = self
            .components
            .iter()
            .filter(|c| c.valid)
            .fold((0.0, 0.0), |(r, i), c| {
                (r + c.reflected * c.reflected, i + c.incident * c.incident)
            });
        if i > 0.0 {
            (r / i).sqrt()
        } else {
            f64::NAN
        }
    }
}

/// Whether `s/L` lies at least [`MIN_SPACING_FRACTION`] from every multiple of 1/2.
pub fn spacing_is_valid(spacing_over_wavelength: f64) -> bool {
    let r = (2.0 * spacing_over_wavelength).rem_euclid(1.0) / 2.0;
    // (a hair of tolerance, so that 0.45 itself counts)
    r.min(0.5 - r) >= MIN_SPACING_FRACTION - 1e-12
}

/// Complex amplitude (re, im) = a - i b of a cos(wt) + b sin(wt) in the record.
fn complex_amplitude(t: &[f64], y: &[f64], omega: f64) -> (f64, f64) {
    let (a, b) = first_harmonic(t, y, omega);
    (a, -b)
}

fn mul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

/// Separate incident (travelling from gauge 1 to gauge 2) and reflected waves in the
/// records `eta1`, `eta2` sampled at the times `t`, gauges `spacing` apart (positive),
/// forcing period `period`, gravity `gravity`, depth `depth`. The window is the last
/// whole number of periods of the record (the record should start and end on the
/// forcing's phase for the harmonics to fall exactly on components; the samples are
/// used from `t_end - n period`). None if the record holds less than one period, a
/// sample is not finite, or the parameters are not positive.
pub fn separate(
    t: &[f64],
    eta1: &[f64],
    eta2: &[f64],
    spacing: f64,
    period: f64,
    gravity: f64,
    depth: f64,
) -> Option<Separation> {
    assert!(t.len() == eta1.len() && t.len() == eta2.len());
    if !(spacing > 0.0 && period > 0.0 && spacing.is_finite()) || t.len() < 2 {
        return None;
    }
    let (t0, t1) = (t[0], t[t.len() - 1]);
    // the last whole number of periods (1 % short still counts, as for the forces)
    let periods = ((t1 - t0) / period + 0.01).floor() as usize;
    if periods == 0 {
        return None;
    }
    let start = (t1 - periods as f64 * period).max(t0);
    let w = super::window(t, start - 1e-9 * period, t1);
    let (t, eta1, eta2) = (&t[w.clone()], &eta1[w.clone()], &eta2[w]);
    if eta1.iter().chain(eta2).any(|v| !v.is_finite()) {
        return None;
    }
    let span = periods as f64 * period;
    let top = (BAND_MAX_F_OVER_F0 * periods as f64).floor() as usize;
    let mut components = Vec::new();
    for j in 1..=top {
        let omega = TAU * j as f64 / span;
        let wave = LinearWave::new(omega, gravity, depth)?;
        let z1 = complex_amplitude(t, eta1, omega);
        let z2 = complex_amplitude(t, eta2, omega);
        let ks = wave.k * spacing;
        let e = (ks.cos(), ks.sin());
        let e_minus = (e.0, -e.1);
        // 1 / (2i sin ks) = -i / (2 sin ks)
        let d = 2.0 * ks.sin();
        let over = |z: (f64, f64)| (z.1 / d, -z.0 / d);
        let zi = mul(z1, e);
        let i = over((zi.0 - z2.0, zi.1 - z2.1));
        let zr = mul(z1, e_minus);
        let r = over((z2.0 - zr.0, z2.1 - zr.1));
        let s_over_l = spacing / wave.wavelength;
        let lag = -(z2.1 * z1.0 - z2.0 * z1.1).atan2(z2.0 * z1.0 + z2.1 * z1.1);
        let turns = ((ks - lag) / TAU).round();
        components.push(Component {
            f_over_f0: j as f64 / periods as f64,
            spacing_over_wavelength: s_over_l,
            incident: i.0.hypot(i.1),
            reflected: r.0.hypot(r.1),
            phase: (r.1.atan2(r.0) - i.1.atan2(i.0) + std::f64::consts::PI).rem_euclid(TAU)
                - std::f64::consts::PI,
            valid: spacing_is_valid(s_over_l) && d.abs() > 0.0,
            apparent_k_over_linear: (lag + TAU * turns) / ks,
        });
    }
    Some(Separation {
        components,
        periods,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Incident a_i cos(k x - w t) plus reflected a_r cos(k x + w t + phase) (x from
    /// gauge 1) at several frequencies, sampled unevenly at the two gauges.
    fn records(
        waves: &[(f64, f64, f64, f64)], // (f/f0, a_i, a_r, phase)
        spacing: f64,
        period: f64,
        g: f64,
        depth: f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        // uneven times, 6 periods starting at t = 3.3 T
        let mut t = Vec::new();
        let (t0, t1) = (3.3 * period, 9.3 * period);
        let mut s = t0;
        let mut k = 0u64;
        while s < t1 {
            t.push(s);
            k += 1;
            s += period / 400.0 * (0.6 + 0.8 * ((k * 7919 % 97) as f64 / 97.0));
        }
        t.push(t1);
        let eta = |x: f64, ti: f64| -> f64 {
            waves
                .iter()
                .map(|&(f, ai, ar, ph)| {
                    let w = LinearWave::of_period(period / f, g, depth).unwrap();
                    let (k, om) = (w.k, w.omega);
                    ai * (k * x - om * ti).cos() + ar * (k * x + om * ti + ph).cos()
                })
                .sum()
        };
        let e1 = t.iter().map(|&ti| eta(0.0, ti)).collect();
        let e2 = t.iter().map(|&ti| eta(spacing, ti)).collect();
        (t, e1, e2)
    }

    /// In the study's units: g = 1/0.35^2, depth 7, KC = 3, gauges a quarter of the
    /// forcing wavelength apart.
    fn setup() -> (f64, f64, f64, f64) {
        let (g, depth, period) = (1.0 / 0.35f64.powi(2), 7.0, 3.0);
        let l = LinearWave::of_period(period, g, depth).unwrap().wavelength;
        (g, depth, period, 0.25 * l)
    }

    /// A lone incident wave 10 % longer than linear theory reads as K_r =
    /// |sin((k - k') s/2)| / |sin((k + k') s/2)|, and its apparent wavenumber is k'.
    #[test]
    fn a_wave_off_the_linear_wavenumber_reads_as_reflection() {
        let (g, depth, period, s) = setup();
        let w = LinearWave::of_period(period, g, depth).unwrap();
        let k1 = 0.9 * w.k;
        let mut t = Vec::new();
        for j in 0..=2400 {
            t.push(3.0 * period + j as f64 * 6.0 * period / 2400.0);
        }
        let e1: Vec<f64> = t.iter().map(|&ti| 0.05 * (w.omega * ti).cos()).collect();
        let e2: Vec<f64> = t
            .iter()
            .map(|&ti| 0.05 * (k1 * s - w.omega * ti).cos())
            .collect();
        let sep = separate(&t, &e1, &e2, s, period, g, depth).unwrap();
        let f0 = sep.at_forcing().unwrap();
        let want = (0.5 * (w.k - k1) * s).sin().abs() / (0.5 * (w.k + k1) * s).sin().abs();
        assert_relative_eq!(f0.coefficient(), want, max_relative = 1e-3);
        assert!((want - 0.079).abs() < 1e-3, "{want}");
        assert_relative_eq!(f0.apparent_k_over_linear, 0.9, max_relative = 1e-4);
    }

    #[test]
    fn known_reflection_is_recovered_exactly() {
        let (g, depth, period, s) = setup();
        // K_r 0.2 at f0 with a phase of 1.1 rad, 0.5 at 1.5 f0 (a component between the
        // harmonics), and a wave of 2 f0 with K_r 0.1
        let waves = [
            (1.0, 0.05, 0.01, 1.1),
            (1.5, 0.02, 0.01, -0.4),
            (2.0, 0.03, 0.003, 2.0),
        ];
        let (t, e1, e2) = records(&waves, s, period, g, depth);
        let sep = separate(&t, &e1, &e2, s, period, g, depth).unwrap();
        assert_eq!(sep.periods, 6);
        let f0 = sep.at_forcing().unwrap();
        // the linear interpolant of 400 samples a period: error ~ (w dt)^2 / 12 = 2e-5
        assert_relative_eq!(f0.incident, 0.05, max_relative = 1e-4);
        assert_relative_eq!(f0.reflected, 0.01, max_relative = 1e-4);
        assert_relative_eq!(sep.kr_forcing(), 0.2, max_relative = 2e-4);
        // reflected a_r cos(kx + wt + ph) = Re[a_r e^{i ph} e^{ikx} e^{iwt}];
        // incident a_i cos(kx - wt) = Re[a_i e^{-ikx} e^{iwt}]: arg(R/I) = ph
        assert!((f0.phase - 1.1).abs() < 1e-4, "{}", f0.phase);
        for &(f, ai, ar, ph) in &waves[1..] {
            let c = sep
                .components
                .iter()
                .find(|c| (c.f_over_f0 - f).abs() < 1e-9)
                .unwrap();
            assert_relative_eq!(c.incident, ai, max_relative = 1e-3);
            assert_relative_eq!(c.reflected, ar, max_relative = 1e-3);
            assert!((c.phase - ph).abs() < 1e-3, "{f}: {}", c.phase);
        }
        // every other component is empty
        let others = sep
            .components
            .iter()
            .filter(|c| waves.iter().all(|w| (w.0 - c.f_over_f0).abs() > 1e-9));
        for c in others {
            assert!(c.incident < 1e-5 && c.reflected < 1e-5, "{c:?}");
        }
        // energy weighting over the valid components
        let valid: Vec<_> = waves
            .iter()
            .filter(|w| {
                spacing_is_valid(
                    s / LinearWave::of_period(period / w.0, g, depth)
                        .unwrap()
                        .wavelength,
                )
            })
            .collect();
        assert!(valid.len() >= 2, "{valid:?}");
        let r: f64 = valid.iter().map(|w| w.2 * w.2).sum();
        let i: f64 = valid.iter().map(|w| w.1 * w.1).sum();
        assert_relative_eq!(sep.kr_band(), (r / i).sqrt(), max_relative = 1e-3);
    }

    #[test]
    fn a_progressive_wave_has_no_reflection() {
        let (g, depth, period, s) = setup();
        let (t, e1, e2) = records(
            &[(1.0, 0.1, 0.0, 0.0), (2.0, 0.02, 0.0, 0.0)],
            s,
            period,
            g,
            depth,
        );
        let sep = separate(&t, &e1, &e2, s, period, g, depth).unwrap();
        assert!(sep.kr_forcing() < 1e-4, "{}", sep.kr_forcing());
        assert!(sep.kr_band() < 1e-4, "{}", sep.kr_band());
        assert_relative_eq!(sep.at_forcing().unwrap().incident, 0.1, max_relative = 1e-4);
        // the same wave read with the gauges the other way round is wholly "reflected"
        let back = separate(&t, &e2, &e1, s, period, g, depth).unwrap();
        assert!(back.kr_forcing() > 1e3, "{}", back.kr_forcing());
    }

    #[test]
    fn the_validity_band_avoids_half_wavelength_spacings() {
        assert!(spacing_is_valid(0.25) && spacing_is_valid(0.05) && spacing_is_valid(0.45));
        assert!(spacing_is_valid(0.75) && spacing_is_valid(0.55));
        assert!(!spacing_is_valid(0.5) && !spacing_is_valid(0.52) && !spacing_is_valid(0.02));
        assert!(!spacing_is_valid(1.0) && !spacing_is_valid(0.97));
        // gauges half a forcing wavelength apart: no valid component at f0
        let (g, depth, period, s) = setup();
        let (t, e1, e2) = records(&[(1.0, 0.1, 0.02, 0.0)], 2.0 * s, period, g, depth);
        let sep = separate(&t, &e1, &e2, 2.0 * s, period, g, depth).unwrap();
        assert!(sep.at_forcing().is_none() && sep.kr_forcing().is_nan());
    }

    #[test]
    fn short_or_broken_records_give_none() {
        let (g, depth, period, s) = setup();
        let t = [0.0, 0.5 * period];
        assert!(separate(&t, &[0.0, 0.1], &[0.0, 0.1], s, period, g, depth).is_none());
        let t = [0.0, 0.5 * period, period];
        let bad = [0.0, f64::NAN, 0.0];
        assert!(separate(&t, &bad, &[0.0; 3], s, period, g, depth).is_none());
        assert!(separate(&t, &[0.0; 3], &[0.0; 3], 0.0, period, g, depth).is_none());
    }
}
