//! The paper's published numbers, drawn as faint reference markers in the report and used by
//! tests. Source: the paper's figures `eu`, `ee`, its hovering table and Table 4 (FORMULATION
//! section 11 and 7).

/// One published (alert rate, risk ratio) point of a logic set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperPoint {
    /// Logic set (`V`, `H`, `S`, `V+H`, `S+H`, `S+V`, `S+V+H`).
    pub logics: &'static str,
    /// OpSuit alert rate.
    pub alert_rate: f64,
    /// LLCEM P(NMAC) risk ratio.
    pub risk_ratio: f64,
}

const fn point(logics: &'static str, alert_rate: f64, risk_ratio: f64) -> PaperPoint {
    PaperPoint {
        logics,
        alert_rate,
        risk_ratio,
    }
}

/// The paper's logic sets in its legend order.
pub const LOGIC_SETS: [&str; 7] = ["V", "H", "S", "V+H", "S+H", "S+V", "S+V+H"];

/// Equipped-unequipped points of the paper's `eu` figure.
pub const PAPER_EU: [PaperPoint; 7] = [
    point("V", 0.078722, 0.0469474173826481),
    point("H", 0.082506, 0.0973151711277574),
    point("S", 0.323348, 0.675826939157848),
    point("V+H", 0.140542, 0.018280679041001),
    point("S+H", 0.32355, 0.0570421127604014),
    point("S+V", 0.325442, 0.0358369638985304),
    point("S+V+H", 0.325526, 0.014367643137025),
];

/// Equipped-equipped points of the paper's `ee` figure.
pub const PAPER_EE: [PaperPoint; 7] = [
    point("V", 0.081172, 0.00709560645884846),
    point("H", 0.096512, 0.0268213805130793),
    point("S", 0.39388, 0.491850621954135),
    point("V+H", 0.111402, 0.00557046793122701),
    point("S+H", 0.39394, 0.014810494462142),
    point("S+V", 0.394558, 0.00532041828719054),
    point("S+V+H", 0.394598, 0.004812616256383),
];

/// The paper's hovering equipped-unequipped risk ratios (speed, vertical, horizontal).
pub const PAPER_HOVERING: [(&str, f64); 3] = [("S", 0.209), ("V", 0.028), ("H", 0.172)];

/// The paper's Table 4 P(NMAC) per responded subset, as a `casx pilot-response --pnmac` list.
pub const PAPER_TABLE4_PNMAC: &str =
    "None=3.01e-3,H=8.08e-5,V=2.14e-5,S=1.32e-3,H+S=4.33e-5,V+S=1.50e-5,H+V=1.68e-5,H+V+S=1.41e-5";

/// ICAO target risk ratio against unequipped intruders.
pub const ICAO_TARGET_EU: f64 = 0.18;

/// ICAO target risk ratio against equipped intruders.
pub const ICAO_TARGET_EE: f64 = 0.04;
