//! The right-of-way rule at the conflict junction, and how SUMO implements it.
use serde::{Deserialize, Serialize};

/// Right-of-way rule at the conflict junction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// Yield sign on the minor approach (SUMO node `priority`, minor link state `m`).
    Yield,
    /// Stop sign on the minor approach (`priority_stop`, link state `s`).
    Stop,
    /// All-way stop (`allway_stop`, link state `w`): first come, first served.
    AllwayStop,
    /// Zipper merge (`zipper`, link state `Z`): alternate merging.
    Zipper,
    /// Priority to the right, no signs (`right_before_left`, link state `=`).
    Priority,
}

impl Rule {
    /// SUMO node type implementing the rule.
    pub fn sumo_node_type(self) -> &'static str {
        match self {
            Rule::Yield => "priority",
            Rule::Stop => "priority_stop",
            Rule::AllwayStop => "allway_stop",
            Rule::Zipper => "zipper",
            Rule::Priority => "right_before_left",
        }
    }
    /// Link state expected on the lower-priority (A) approach's link.
    pub fn minor_link_state(self) -> char {
        match self {
            Rule::Yield => 'm',
            Rule::Stop => 's',
            Rule::AllwayStop => 'w',
            Rule::Zipper => 'Z',
            Rule::Priority => '=',
        }
    }
    /// Whether both approaches have equal priority (A is then fixed by geometry).
    pub fn equal_priority(self) -> bool {
        matches!(self, Rule::AllwayStop | Rule::Zipper | Rule::Priority)
    }
}
