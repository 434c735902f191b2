//! The settings every Monte Carlo integrator reads, parsed once (Mitsuba 3's
//! `MonteCarloIntegrator`), in snake_case or Mitsuba 0.6's camelCase:
//!
//! ```xml
//! <integer name="max_depth" value="-1"/>         <!-- maxDepth: segments, −1 unbounded -->
//! <integer name="rr_depth" value="5"/>           <!-- rrDepth: Russian roulette from here -->
//! <boolean name="hide_emitters" value="false"/>  <!-- hideEmitters: see `HideEmitters` -->
//! ```
//!
//! Depth counts path segments, as Mitsuba counts it: 1 shows the emitters seen directly, 2 adds
//! direct light.

use super::HideEmitters;
use crate::props::{Props, SceneResult};

/// `max_depth`, `rr_depth` and `hide_emitters`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MonteCarlo {
    /// Longest path in segments (`u32::MAX`: unbounded).
    pub max_depth: u32,
    /// Depth from which Russian roulette may end paths.
    pub rr_depth: u32,
    /// What the camera sees of the emitters it sees directly.
    pub hide_emitters: HideEmitters,
}

impl Default for MonteCarlo {
    fn default() -> MonteCarlo {
        MonteCarlo { max_depth: u32::MAX, rr_depth: 5, hide_emitters: HideEmitters::No }
    }
}

impl MonteCarlo {
    /// Reads the three settings of the module docs.
    pub fn from_props(props: &Props) -> SceneResult<MonteCarlo> {
        let max = i64::from(u32::MAX - 1);
        let max_depth = props.get_count(("max_depth", "maxDepth"), -1, -1, max)?;
        let rr_depth = props.get_count(("rr_depth", "rrDepth"), 5, 1, max)?;
        let hide_emitters = HideEmitters::from_props(props, props.either("hide_emitters", "hideEmitters")?)?;
        Ok(MonteCarlo {
            max_depth: if max_depth == -1 { u32::MAX } else { max_depth as u32 },
            rr_depth: rr_depth as u32,
            hide_emitters,
        })
    }
}
