//! The colour scale of RM on the tip path: matplotlib's viridis (readable in grey and by the colour-blind), one range
//! for every plan in a view so that their colours compare. The page draws its legend from the same stops.

/// Viridis at 0, ¼, ½, ¾ and 1.
pub const STOPS: [[u8; 3]; 5] = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];

/// The RM range (kg) that the scale spans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    pub min: f64,
    pub max: f64,
}

impl Scale {
    /// The range of `values`, widened to 1 g at least so that a constant RM still maps to one colour.
    pub fn spanning(values: impl Iterator<Item = f64>) -> Scale {
        let (mut min, mut max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if !(min <= max) {
            (min, max) = (0.0, 1.0);
        }
        let pad = (1e-3 - (max - min)).max(0.0) / 2.0;
        Scale { min: min - pad, max: max + pad }
    }

    /// The colour of `rm` as `#rrggbb`, linear between the stops (clamped to the ends).
    pub fn colour(&self, rm: f64) -> String {
        let x = ((rm - self.min) / (self.max - self.min)).clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
        let k = (x.floor() as usize).min(STOPS.len() - 2);
        let w = x - k as f64;
        let (a, b) = (STOPS[k], STOPS[k + 1]);
        hex(&std::array::from_fn(|i| (a[i] as f64 + w * (b[i] as f64 - a[i] as f64)).round() as u8))
    }
}

pub fn hex(c: &[u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_middle_are_the_stops() {
        let s = Scale::spanning([1.0, 3.0, 2.0].into_iter());
        assert_eq!((s.min, s.max), (1.0, 3.0));
        assert_eq!(s.colour(1.0), "#440154");
        assert_eq!(s.colour(2.0), "#21918c");
        assert_eq!(s.colour(3.0), "#fde725");
        assert_eq!(s.colour(9.0), "#fde725");
        let flat = Scale::spanning([0.5, 0.5].into_iter());
        assert!(flat.max - flat.min >= 1e-3 - 1e-12 && flat.colour(0.5) == "#21918c");
    }
}
