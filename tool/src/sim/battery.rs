//! A simple battery: open-circuit voltage falling linearly with the consumed charge, plus a sag
//! under load through an internal resistance. The current is modelled as proportional to
//! Σ f_i^1.5 (ideal momentum-theory power at fixed voltage), so the consumed charge grows with
//! ∫ Σ f_i^1.5 dt.
//!
//! v_oc = v_empty + (v_full − v_empty) (1 − Q / Q_cap),  I = k_I Σ max(f_i, 0)^1.5,
//! vbat = v_oc − R_int I.

/// Battery parameters (defaults: a 3-cell 1 Ah LiPo as on the AR.Drone 2.0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryParams {
    /// Number of LiPo cells (4.2 V full, 3.5 V at the end of the linear range per cell).
    pub cells: u32,
    /// Capacity Q_cap, A s (1 Ah = 3600 A s).
    pub capacity_as: f64,
    /// Current per N^1.5 of Σ f_i^1.5, A/N^1.5 (1.6: about 8.8 A in the reference hover).
    pub current_per_thrust15: f64,
    /// Internal resistance R_int, Ω.
    pub internal_resistance: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self { cells: 3, capacity_as: 3600.0, current_per_thrust15: 1.6, internal_resistance: 0.05 }
    }
}

impl BatteryParams {
    /// Cells for a pack whose nominal full voltage is `v_ref` V (at least one cell).
    pub fn with_cells_for(self, v_ref: f64) -> Self {
        Self { cells: ((v_ref / 4.2).round() as u32).max(1), ..self }
    }

    /// Full open-circuit voltage, V.
    pub fn v_full(&self) -> f64 {
        4.2 * self.cells as f64
    }

    /// Current drawn at rotor thrusts `thrusts` (N), A.
    pub fn current(&self, thrusts: &[f64]) -> f64 {
        self.current_per_thrust15 * thrusts.iter().map(|f| f.max(0.0).powf(1.5)).sum::<f64>()
    }

    /// Terminal voltage under load, V, after consuming `charge_as` A s and drawing `current` A.
    pub fn voltage(&self, charge_as: f64, current: f64) -> f64 {
        let cells = self.cells as f64;
        let soc = (1.0 - charge_as / self.capacity_as).clamp(0.0, 1.0);
        let v_oc = cells * (3.5 + 0.7 * soc);
        v_oc - self.internal_resistance * current
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voltage_falls_with_charge_and_load() {
        let b = BatteryParams::default();
        assert!((b.voltage(0.0, 0.0) - 12.6).abs() < 1e-12);
        let i = b.current(&[1.2336; 4]);
        assert!((i - 8.7).abs() < 0.3, "hover current {i}");
        assert!(b.voltage(0.0, i) < 12.6);
        assert!(b.voltage(1800.0, 0.0) < b.voltage(0.0, 0.0));
        assert_eq!(BatteryParams::default().with_cells_for(16.8).cells, 4);
    }
}
