//! Which search a sweep runs per n ([`Search`]): the one choice, the same
//! in flags (`--search`), state.json and results.json, with `auto`
//! resolved here per objective. Plain data; never searches.

use crate::optimize::score::scored::Objective;

crate::named_enum! {
    /// Which search a sweep runs per n.
    pub enum Search {
        /// Chosen per objective ([`Search::resolve`]); a sweep's saved
        /// settings hold what it resolved to.
        Auto = "auto",
        /// Exact gains over candidate markers ([`super::lattice`]), then
        /// the local search off the lattice from its placement.
        Lattice = "lattice",
        /// The sampled search: a greedy start, then the local search or the
        /// GA ([`super::driver`]).
        Sampled = "sampled",
    }
}

impl Search {
    /// The search a run makes: `auto` is the search over candidates for
    /// the additive objectives but accuracy, the sampled one for cost
    /// (whose components are not additive) and accuracy (measured,
    /// BENCHMARKS.md: on the default sweep, u_shape 2..20 both placements,
    /// the search over candidates took over 15 minutes against the sampled
    /// search's 6 on the same loaded machine: its exact accuracy gains
    /// judge pairs of markers per cell, over thousands of inside
    /// candidates). Any other choice is itself.
    pub fn resolve(self, objective: Objective) -> Search {
        match self {
            Search::Auto if matches!(objective, Objective::Cost | Objective::Accuracy) => {
                Search::Sampled
            }
            Search::Auto => Search::Lattice,
            chosen => chosen,
        }
    }
}
