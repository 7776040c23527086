//! Reads every model description under `modelDescription/` with quick-xml + serde and
//! generates the Rust variable tables (value references, types, causalities,
//! variabilities, units, start values), so that code and XML cannot drift.
//! It also checks the XML's ModelStructure against its variables.

use serde::Deserialize;
use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;
use std::path::Path;

#[derive(Deserialize)]
struct Fmd {
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@modelName", default)]
    model_name: Option<String>,
    #[serde(rename = "@description", default)]
    description: Option<String>,
    #[serde(rename = "@author", default)]
    author: Option<String>,
    #[serde(rename = "@version", default)]
    version: Option<String>,
    #[serde(rename = "@generationTool", default)]
    generation_tool: Option<String>,
    #[serde(rename = "@variableNamingConvention", default)]
    variable_naming_convention: Option<String>,
    #[serde(rename = "VendorAnnotations", default)]
    vendor_annotations: Option<VendorAnnotations>,
    #[serde(rename = "@numberOfEventIndicators", default)]
    number_of_event_indicators: Option<usize>,
    #[serde(rename = "ModelExchange", default)]
    model_exchange: Option<CoSimulation>,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulation,
    #[serde(rename = "TypeDefinitions", default)]
    type_definitions: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories", default)]
    log_categories: Option<LogCategories>,
    #[serde(rename = "ModelVariables")]
    model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    model_structure: ModelStructure,
}

/// `<VendorAnnotations><Tool name="dynamic_stall_fmi3"><Fmi3><Arrays .../><EventIndicator .../></Fmi3></Tool>`:
/// what the FMI 3.0 description needs beyond the FMI 2.0 one (FMI 2.0 allows one element of any
/// content in a Tool).
#[derive(Deserialize)]
struct VendorAnnotations {
    #[serde(rename = "Tool", default)]
    tools: Vec<Tool>,
}

#[derive(Deserialize)]
struct Tool {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "Fmi3", default)]
    fmi3: Option<Fmi3Annotation>,
}

#[derive(Deserialize)]
struct Fmi3Annotation {
    #[serde(rename = "Arrays", default)]
    arrays: Option<Arrays>,
    #[serde(rename = "EventIndicator", default)]
    event_indicators: Vec<EventIndicatorDecl>,
}

#[derive(Deserialize)]
struct Arrays {
    #[serde(rename = "@dimension")]
    dimension: String,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@perStationParameters", default)]
    per_station_parameters: String,
}

#[derive(Deserialize)]
struct EventIndicatorDecl {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description", default)]
    description: Option<String>,
}

#[derive(Deserialize)]
struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: String,
    #[serde(rename = "@providesDirectionalDerivative", default)]
    provides_directional_derivative: Option<String>,
    #[serde(rename = "@canGetAndSetFMUstate", default)]
    can_get_and_set_fmu_state: Option<String>,
    #[serde(rename = "@canSerializeFMUstate", default)]
    can_serialize_fmu_state: Option<String>,
}

#[derive(Deserialize)]
struct TypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    simple_types: Vec<SimpleType>,
}

#[derive(Deserialize)]
struct SimpleType {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "Enumeration")]
    enumeration: Option<EnumerationType>,
}

#[derive(Deserialize)]
struct EnumerationType {
    #[serde(rename = "Item", default)]
    items: Vec<Item>,
}

#[derive(Deserialize)]
struct Item {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@value")]
    value: i32,
    #[serde(rename = "@description", default)]
    description: Option<String>,
}

#[derive(Deserialize)]
struct LogCategories {
    #[serde(rename = "Category", default)]
    categories: Vec<Category>,
}

#[derive(Deserialize)]
struct Category {
    #[serde(rename = "@name")]
    name: String,
}

#[derive(Deserialize)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    variables: Vec<ScalarVariable>,
}

#[derive(Deserialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@causality", default)]
    causality: Option<String>,
    #[serde(rename = "@variability", default)]
    variability: Option<String>,
    #[serde(rename = "@initial", default)]
    initial: Option<String>,
    #[serde(rename = "@description", default)]
    description: Option<String>,
    #[serde(rename = "Real")]
    real: Option<TypeAttrs>,
    #[serde(rename = "Integer")]
    integer: Option<TypeAttrs>,
    #[serde(rename = "Boolean")]
    boolean: Option<TypeAttrs>,
    #[serde(rename = "String")]
    string: Option<TypeAttrs>,
    #[serde(rename = "Enumeration")]
    enumeration: Option<TypeAttrs>,
}

impl ScalarVariable {
    /// The FMI 2.0 type name and attributes of the variable's type element.
    fn typed(&self) -> Option<(&'static str, &TypeAttrs)> {
        [
            ("Real", &self.real),
            ("Integer", &self.integer),
            ("Boolean", &self.boolean),
            ("String", &self.string),
            ("Enumeration", &self.enumeration),
        ]
        .into_iter()
        .find_map(|(name, a)| a.as_ref().map(|a| (name, a)))
    }
}

#[derive(Deserialize, Default)]
struct TypeAttrs {
    #[serde(rename = "@start", default)]
    start: Option<String>,
    #[serde(rename = "@unit", default)]
    unit: Option<String>,
    #[serde(rename = "@displayUnit", default)]
    display_unit: Option<String>,
    #[serde(rename = "@min", default)]
    min: Option<String>,
    #[serde(rename = "@max", default)]
    max: Option<String>,
    #[serde(rename = "@declaredType", default)]
    declared_type: Option<String>,
    /// Real only: the index of the state this variable is the derivative of.
    #[serde(rename = "@derivative", default)]
    derivative: Option<usize>,
    #[serde(rename = "@nominal", default)]
    nominal: Option<String>,
}

#[derive(Deserialize)]
struct ModelStructure {
    #[serde(rename = "Outputs", default)]
    outputs: Option<Unknowns>,
    #[serde(rename = "Derivatives", default)]
    derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns", default)]
    initial_unknowns: Option<Unknowns>,
}

#[derive(Deserialize)]
struct Unknowns {
    #[serde(rename = "Unknown", default)]
    unknowns: Vec<Unknown>,
}

#[derive(Deserialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", default)]
    dependencies: Option<String>,
}

fn camel(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

fn fail(file: &Path, msg: String) -> ! {
    panic!("{}: {}", file.display(), msg)
}

/// Appends the tables of one model description; returns its model identifier.
fn generate(file: &Path, module: &str, out: &mut String) -> String {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| fail(file, format!("cannot read: {e}")));
    let fmd: Fmd = quick_xml::de::from_str(&text).unwrap_or_else(|e| fail(file, format!("cannot parse: {e}")));

    let enums: BTreeMap<String, Vec<(i32, String)>> = fmd
        .type_definitions
        .iter()
        .flat_map(|t| t.simple_types.iter())
        .filter_map(|st| {
            st.enumeration.as_ref().map(|e| (st.name.clone(), e.items.iter().map(|i| (i.value, i.name.clone())).collect()))
        })
        .collect();

    let vars = &fmd.model_variables.variables;
    let mut seen: HashSet<(&str, u32)> = HashSet::new();
    let mut names: HashSet<&str> = HashSet::new();
    let _ = writeln!(out, "/// Generated from `{}` by build.rs.", file.display());
    let _ = writeln!(out, "#[allow(dead_code)]\npub mod {module} {{");
    let _ = writeln!(out, "    use crate::model::*;");
    let _ = writeln!(out, "    pub const GUID: &str = {:?};", fmd.guid);
    let _ = writeln!(out, "    pub const MODEL_IDENTIFIER: &str = {:?};", fmd.co_simulation.model_identifier);
    let cats: Vec<String> =
        fmd.log_categories.iter().flat_map(|l| l.categories.iter().map(|c| c.name.clone())).collect();
    let _ = writeln!(out, "    pub const LOG_CATEGORIES: &[&str] = &{cats:?};");
    let mut table = String::new();
    let mut consts = String::new();
    let mut lookup: BTreeMap<&str, Vec<(u32, usize)>> = BTreeMap::new();
    for (i, v) in vars.iter().enumerate() {
        let Some((ty, attrs)) = v.typed() else { fail(file, format!("variable {} has no type element", v.name)) };
        let accessor = if ty == "Enumeration" { "Integer" } else { ty };
        if !seen.insert((accessor, v.value_reference)) {
            fail(file, format!("value reference {} used twice for {accessor}", v.value_reference));
        }
        if !names.insert(&v.name) {
            fail(file, format!("variable name {} used twice", v.name));
        }
        lookup.entry(accessor).or_default().push((v.value_reference, i));
        let causality = match v.causality.as_deref().unwrap_or("local") {
            "parameter" => "Parameter",
            "calculatedParameter" => "CalculatedParameter",
            "input" => "Input",
            "output" => "Output",
            "local" => "Local",
            "independent" => "Independent",
            c => fail(file, format!("{}: unknown causality {c}", v.name)),
        };
        let variability = match v.variability.as_deref().unwrap_or("continuous") {
            "constant" => "Constant",
            "fixed" => "Fixed",
            "tunable" => "Tunable",
            "discrete" => "Discrete",
            "continuous" => "Continuous",
            c => fail(file, format!("{}: unknown variability {c}", v.name)),
        };
        let start = match (&attrs.start, ty) {
            (None, _) => "Start::None".to_string(),
            (Some(s), "Real") => {
                let x: f64 = s.parse().unwrap_or_else(|_| fail(file, format!("{}: bad start {s}", v.name)));
                format!("Start::Real({x:?})")
            }
            (Some(s), "Integer" | "Enumeration") => {
                let x: i32 = s.parse().unwrap_or_else(|_| fail(file, format!("{}: bad start {s}", v.name)));
                format!("Start::Integer({x})")
            }
            (Some(s), "Boolean") => match s.as_str() {
                "true" | "1" => "Start::Boolean(true)".into(),
                "false" | "0" => "Start::Boolean(false)".into(),
                _ => fail(file, format!("{}: bad start {s}", v.name)),
            },
            (Some(s), _) => format!("Start::String({s:?})"),
        };
        let items = match (ty, &attrs.declared_type) {
            ("Enumeration", Some(d)) => {
                let it = enums.get(d).unwrap_or_else(|| fail(file, format!("{}: unknown type {d}", v.name)));
                let body: Vec<String> = it.iter().map(|(val, n)| format!("({val}, {n:?})")).collect();
                format!("&[{}]", body.join(", "))
            }
            ("Enumeration", None) => fail(file, format!("{}: enumeration without declaredType", v.name)),
            _ => "&[]".into(),
        };
        let unit = attrs.unit.clone().unwrap_or_default();
        let _ = writeln!(
            table,
            "        Variable {{ name: {:?}, value_reference: {}, var_type: VarType::{ty}, causality: Causality::{causality}, variability: Variability::{variability}, unit: {unit:?}, start: {start}, items: {items} }},",
            v.name, v.value_reference
        );
        let _ = writeln!(consts, "        pub const {}: usize = {i};", const_name(&v.name));
        if ty == "Enumeration" {
            if let Some(d) = &attrs.declared_type {
                for (val, n) in &enums[d] {
                    let _ = writeln!(consts, "        pub const {}_{}: i32 = {val};", v.name.to_uppercase(), n.to_uppercase());
                }
                let _ = camel(d);
            }
        }
    }
    // ModelStructure checks: each output listed once in Outputs, indices point to outputs,
    // dependencies point to inputs.
    let outputs: Vec<usize> =
        vars.iter().enumerate().filter(|(_, v)| v.causality.as_deref() == Some("output")).map(|(i, _)| i + 1).collect();
    {
        let listed: Vec<usize> =
            fmd.model_structure.outputs.as_ref().map(|u| u.unknowns.iter().map(|x| x.index).collect()).unwrap_or_default();
        if listed != outputs {
            fail(file, format!("ModelStructure/Outputs lists {listed:?}, the outputs are {outputs:?}"));
        }
    }
    {
        let section = "InitialUnknowns";
        for u in fmd.model_structure.initial_unknowns.iter().flat_map(|u| u.unknowns.iter()) {
            for d in u.dependencies.as_deref().unwrap_or("").split_whitespace() {
                let d: usize = d.parse().unwrap_or_else(|_| fail(file, format!("{section}: bad dependency {d}")));
                let ok = vars.get(d.wrapping_sub(1)).map(|v| v.causality.as_deref() == Some("input")).unwrap_or(false);
                if !ok {
                    fail(file, format!("{section}: unknown {} depends on {d}, which is not an input", u.index));
                }
            }
        }
    }
    // Model Exchange: the continuous states in the order of ModelStructure/Derivatives
    // (the order of fmi2GetContinuousStates), each the `derivative` target of its
    // derivative; their nominal values; the event indicators.
    if let Some(me) = &fmd.model_exchange {
        if me.model_identifier != fmd.co_simulation.model_identifier {
            fail(file, format!(
                "ModelExchange modelIdentifier {} differs from CoSimulation's {}",
                me.model_identifier, fmd.co_simulation.model_identifier
            ));
        }
    }
    let real_attrs = |i: usize| vars.get(i).and_then(|v| v.real.as_ref());
    let continuous = |i: usize| {
        real_attrs(i).is_some() && vars[i].variability.as_deref().unwrap_or("continuous") == "continuous"
    };
    let mut states = Vec::new();
    let mut derivatives = Vec::new();
    let mut nominals = Vec::new();
    for u in fmd.model_structure.derivatives.iter().flat_map(|d| d.unknowns.iter()) {
        let d = u.index.wrapping_sub(1);
        let Some(state) = real_attrs(d).and_then(|a| a.derivative) else {
            fail(file, format!("ModelStructure/Derivatives: variable {} has no derivative attribute", u.index))
        };
        let x = state.wrapping_sub(1);
        if !continuous(d) || !continuous(x) {
            fail(file, format!("ModelStructure/Derivatives: {} and its state {state} must be continuous Reals", u.index));
        }
        if states.contains(&x) {
            fail(file, format!("state {state} has two derivatives"));
        }
        let nominal = match real_attrs(x).and_then(|a| a.nominal.as_deref()) {
            None => 1.0,
            Some(t) => t.parse::<f64>().ok().filter(|n| *n > 0.0 && n.is_finite()).unwrap_or_else(|| {
                fail(file, format!("{}: nominal {t} is not a number > 0", vars[x].name))
            }),
        };
        states.push(x);
        derivatives.push(d);
        nominals.push(nominal);
    }
    for (i, v) in vars.iter().enumerate() {
        if v.real.as_ref().and_then(|a| a.derivative).is_some() && !derivatives.contains(&i) {
            fail(file, format!("{} has a derivative attribute but is not in ModelStructure/Derivatives", v.name));
        }
    }
    if fmd.model_exchange.is_none() && !states.is_empty() {
        fail(file, "continuous states are declared without a ModelExchange element".into());
    }
    // Outputs and Derivatives depend on inputs and states (the knowns of Continuous-Time
    // Mode); InitialUnknowns on inputs (the states start from calculated values).
    let is_input = |d: usize| vars.get(d.wrapping_sub(1)).map(|v| v.causality.as_deref() == Some("input")).unwrap_or(false);
    for (section, list) in [("Outputs", &fmd.model_structure.outputs), ("Derivatives", &fmd.model_structure.derivatives)] {
        for u in list.iter().flat_map(|u| u.unknowns.iter()) {
            for d in u.dependencies.as_deref().unwrap_or("").split_whitespace() {
                let d: usize = d.parse().unwrap_or_else(|_| fail(file, format!("{section}: bad dependency {d}")));
                if !(is_input(d) || states.contains(&d.wrapping_sub(1))) {
                    fail(file, format!("{section}: unknown {} depends on {d}, which is neither an input nor a state", u.index));
                }
            }
        }
    }
    // InitialUnknowns: exactly the outputs, calculated parameters, and the states and
    // derivatives whose initial is calculated or approx (FMI 2.0, ModelStructure), in order.
    let initial_of = |i: usize| -> &str {
        let v = &vars[i];
        let dflt = match v.causality.as_deref() {
            Some("output") | Some("local") | Some("calculatedParameter") => "calculated",
            _ => "exact",
        };
        v.initial.as_deref().unwrap_or(dflt)
    };
    let mut expected: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.causality.as_deref(), Some("output") | Some("calculatedParameter")))
        .map(|(i, _)| i)
        .collect();
    for &i in states.iter().chain(derivatives.iter()) {
        if matches!(initial_of(i), "calculated" | "approx") {
            expected.push(i);
        }
    }
    expected.sort();
    expected.dedup();
    let expected: Vec<usize> = expected.into_iter().map(|i| i + 1).collect();
    let listed: Vec<usize> =
        fmd.model_structure.initial_unknowns.iter().flat_map(|u| u.unknowns.iter().map(|x| x.index)).collect();
    if listed != expected {
        fail(file, format!("ModelStructure/InitialUnknowns lists {listed:?}; FMI 2.0 asks for {expected:?} in this order"));
    }
    let n_events = fmd.number_of_event_indicators.unwrap_or(0);
    let list = |xs: &[usize]| xs.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ");
    let _ = writeln!(out, "    /// Table indices of the continuous states, in the order of ModelStructure/Derivatives.");
    let _ = writeln!(out, "    pub static STATES: &[usize] = &[{}];", list(&states));
    let _ = writeln!(out, "    /// Table indices of their derivatives, in the same order.");
    let _ = writeln!(out, "    pub static DERIVATIVES: &[usize] = &[{}];", list(&derivatives));
    let noms: Vec<String> = nominals.iter().map(|n| format!("{n:?}")).collect();
    let _ = writeln!(out, "    pub static STATE_NOMINALS: &[f64] = &[{}];", noms.join(", "));
    let _ = writeln!(out, "    pub const NUMBER_OF_EVENT_INDICATORS: usize = {n_events};");
    let _ = writeln!(out, "    pub const MODEL_EXCHANGE: bool = {};", fmd.model_exchange.is_some());
    let _ = writeln!(out, "    pub static VARIABLES: &[Variable] = &[\n{table}    ];");
    let _ = writeln!(out, "    /// Table indices of the variables, by name.\n    pub mod idx {{\n{consts}    }}");
    let _ = writeln!(out, "    fn lookup(accessor: VarType, vr: u32) -> Option<usize> {{\n        match (accessor, vr) {{");
    for (accessor, list) in &lookup {
        for (vr, i) in list {
            let _ = writeln!(out, "            (VarType::{accessor}, {vr}) => Some({i}),");
        }
    }
    let _ = writeln!(out, "            _ => None,\n        }}\n    }}");
    let _ = writeln!(
        out,
        "    pub static DESCRIPTION: Description = Description {{ model_identifier: MODEL_IDENTIFIER, guid: GUID, log_categories: LOG_CATEGORIES, variables: VARIABLES, lookup, model_exchange: MODEL_EXCHANGE, states: STATES, derivatives: DERIVATIVES, state_nominals: STATE_NOMINALS, number_of_event_indicators: NUMBER_OF_EVENT_INDICATORS }};"
    );
    let fmi3 = Fmi3Plan { file, text: &text, fmd: &fmd };
    fmi3.generate(out);
    let _ = writeln!(out, "}}");
    fmd.co_simulation.model_identifier.clone()
}

/// XML attribute text: `&`, `<`, `>` and `"` escaped.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The raw text of the element `<tag ...>...</tag>` or `<tag .../>` of the FMI 2.0 file, copied
/// unchanged into the FMI 3.0 one (units, log categories, default experiment are the same in both).
fn raw_element<'a>(text: &'a str, tag: &str) -> Option<&'a str> {
    let open = format!("<{tag}");
    let mut from = 0;
    while let Some(at) = text[from..].find(&open).map(|i| i + from) {
        let after = &text[at + open.len()..];
        if after.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
            let head_end = at + open.len() + after.find('>')?;
            if text[..head_end].ends_with('/') {
                return Some(&text[at..=head_end]);
            }
            let close = format!("</{tag}>");
            let end = text[head_end..].find(&close)? + head_end + close.len();
            return Some(&text[at..end]);
        }
        from = at + open.len();
    }
    None
}

/// What the FMI 3.0 layer and description of one FMU are generated from: its FMI 2.0 description
/// (the single source of variables) and the `dynamic_stall_fmi3` vendor annotation.
struct Fmi3Plan<'a> {
    file: &'a Path,
    text: &'a str,
    fmd: &'a Fmd,
}

/// The value reference of the independent variable `time` that FMI 3.0 requires.
const FMI3_TIME_VR: u32 = 0;
/// The largest number of stations (a bound on what one instance allocates).
const FMI3_MAX_STATIONS: u64 = 100_000;

impl Fmi3Plan<'_> {
    fn generate(&self, out: &mut String) {
        let (file, fmd) = (self.file, self.fmd);
        let vars = &fmd.model_variables.variables;
        let tool = fmd
            .vendor_annotations
            .iter()
            .flat_map(|v| v.tools.iter())
            .find(|t| t.name == "dynamic_stall_fmi3")
            .and_then(|t| t.fmi3.as_ref());
        let arrays = tool.and_then(|t| t.arrays.as_ref());
        // FMI 3.0 value references are unique across all types (FMI 2.0 only within one).
        let mut vrs: BTreeMap<u32, String> = BTreeMap::new();
        let mut claim = |vr: u32, name: &str| {
            if let Some(other) = vrs.insert(vr, name.to_string()) {
                fail(file, format!("FMI 3.0 needs unique value references: {vr} is {other} and {name}"));
            }
        };
        claim(FMI3_TIME_VR, "time (the FMI 3.0 independent variable)");
        for v in vars {
            claim(v.value_reference, &v.name);
        }
        if let Some(a) = arrays {
            claim(a.value_reference, &a.dimension);
        }
        // One Float64 variable per FMI 2.0 event indicator (FMI 3.0 lists event indicators as variables).
        let n_events = fmd.number_of_event_indicators.unwrap_or(0);
        let declared = tool.map(|t| t.event_indicators.as_slice()).unwrap_or(&[]);
        if !declared.is_empty() && declared.len() != n_events {
            fail(file, format!("{} EventIndicator annotations for numberOfEventIndicators = {n_events}", declared.len()));
        }
        let events: Vec<(u32, String, String)> = (0..n_events)
            .map(|k| match declared.get(k) {
                Some(d) => (d.value_reference, d.name.clone(), d.description.clone().unwrap_or_default()),
                None => (1000 + k as u32, format!("event_indicator_{}", k + 1), format!("event indicator {}", k + 1)),
            })
            .collect();
        for (vr, name, _) in &events {
            claim(*vr, name);
        }
        let per_station_params: Vec<&str> =
            arrays.map(|a| a.per_station_parameters.split_whitespace().collect()).unwrap_or_default();
        for p in &per_station_params {
            let ok = vars.iter().any(|v| v.name == *p && v.causality.as_deref() == Some("parameter"));
            if !ok {
                fail(file, format!("perStationParameters: {p} is not a parameter of this model description"));
            }
        }
        let per_station: Vec<bool> = vars
            .iter()
            .map(|v| {
                arrays.is_some()
                    && match v.causality.as_deref().unwrap_or("local") {
                        "input" | "output" | "local" => true,
                        "parameter" => per_station_params.contains(&v.name.as_str()),
                        _ => false,
                    }
            })
            .collect();
        let xml = self.xml(arrays, &per_station, &events);
        let id = &fmd.co_simulation.model_identifier;
        let dir = std::env::var("OUT_DIR").expect("OUT_DIR");
        let path = Path::new(&dir).join(format!("{id}.fmi3.xml"));
        std::fs::write(&path, xml).expect("write the FMI 3.0 model description");
        let flags: Vec<String> = per_station.iter().map(|b| b.to_string()).collect();
        let ev: Vec<String> = events.iter().map(|(vr, n, _)| format!("({vr}, {n:?})")).collect();
        let _ = writeln!(out, "    /// The FMI 3.0 view of this FMU (generated from the same model description).");
        let _ = writeln!(
            out,
            "    pub static FMI3: Fmi3Description = Fmi3Description {{ base: &DESCRIPTION, stations_vr: {:?}, \
             max_stations: {FMI3_MAX_STATIONS}, per_station: &[{}], event_indicators: &[{}], time_vr: {FMI3_TIME_VR}, \
             model_description_xml: include_str!(concat!(env!(\"OUT_DIR\"), \"/{id}.fmi3.xml\")) }};",
            arrays.map(|a| a.value_reference),
            flags.join(", "),
            ev.join(", ")
        );
    }

    /// The FMI 3.0 modelDescription.xml.
    fn xml(&self, arrays: Option<&Arrays>, per_station: &[bool], events: &[(u32, String, String)]) -> String {
        let (file, fmd, text) = (self.file, self.fmd, self.text);
        let vars = &fmd.model_variables.variables;
        let mut x = String::new();
        let attr = |x: &mut String, name: &str, value: &Option<String>| {
            if let Some(v) = value {
                let sep = if name.starts_with('\n') { "" } else { " " };
                let _ = write!(x, "{sep}{name}=\"{}\"", xml_escape(v));
            }
        };
        let _ = writeln!(x, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
        let _ = writeln!(
            x,
            "<!-- Generated by build.rs from {} (FMI 2.0, the single source of variables): do not edit. -->",
            file.display()
        );
        let _ = write!(x, "<fmiModelDescription\n  fmiVersion=\"3.0\"");
        attr(&mut x, "\n  modelName", &fmd.model_name);
        let _ = write!(x, "\n  instantiationToken=\"{}\"", xml_escape(&fmd.guid));
        attr(&mut x, "\n  description", &fmd.description);
        attr(&mut x, "\n  author", &fmd.author);
        attr(&mut x, "\n  version", &fmd.version);
        attr(&mut x, "\n  generationTool", &fmd.generation_tool);
        attr(&mut x, "\n  variableNamingConvention", &fmd.variable_naming_convention);
        let _ = writeln!(x, ">");
        let yes = |v: &Option<String>| v.as_deref() == Some("true");
        let common = |x: &mut String, cs: &CoSimulation| {
            let dd = yes(&cs.provides_directional_derivative);
            let _ = write!(
                x,
                "    modelIdentifier=\"{}\"\n    needsExecutionTool=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    \
                 canGetAndSetFMUState=\"{}\"\n    canSerializeFMUState=\"{}\"\n    providesDirectionalDerivatives=\"{dd}\"\n    \
                 providesAdjointDerivatives=\"{dd}\"",
                cs.model_identifier,
                yes(&cs.can_get_and_set_fmu_state),
                yes(&cs.can_serialize_fmu_state)
            );
        };
        if let Some(me) = &fmd.model_exchange {
            let _ = writeln!(x, "  <ModelExchange");
            common(&mut x, me);
            let _ = writeln!(x, "\n    needsCompletedIntegratorStep=\"false\"/>");
        }
        let _ = writeln!(x, "  <CoSimulation");
        common(&mut x, &fmd.co_simulation);
        let _ = writeln!(
            x,
            "\n    canHandleVariableCommunicationStepSize=\"true\"\n    maxOutputDerivativeOrder=\"0\"\n    hasEventMode=\"false\"/>"
        );
        if let Some(units) = raw_element(text, "UnitDefinitions") {
            let _ = writeln!(x, "  {units}");
        }
        if let Some(types) = &fmd.type_definitions {
            let _ = writeln!(x, "  <TypeDefinitions>");
            for st in &types.simple_types {
                let Some(e) = &st.enumeration else {
                    fail(file, format!("type {}: only enumerations are carried over to FMI 3.0", st.name))
                };
                let _ = writeln!(x, "    <EnumerationType name=\"{}\">", xml_escape(&st.name));
                for i in &e.items {
                    let _ = write!(x, "      <Item name=\"{}\" value=\"{}\"", xml_escape(&i.name), i.value);
                    attr(&mut x, "description", &i.description);
                    let _ = writeln!(x, "/>");
                }
                let _ = writeln!(x, "    </EnumerationType>");
            }
            let _ = writeln!(x, "  </TypeDefinitions>");
        }
        if let Some(cats) = raw_element(text, "LogCategories") {
            let _ = writeln!(x, "  {}", cats.replace("fmi2", "fmi3"));
        }
        if let Some(de) = raw_element(text, "DefaultExperiment") {
            let _ = writeln!(x, "  {de}");
        }
        let _ = writeln!(x, "  <ModelVariables>");
        let unit_s = if text.contains("<Unit name=\"s\"") { " unit=\"s\"" } else { "" };
        let _ = writeln!(
            x,
            "    <Float64 name=\"time\" valueReference=\"{FMI3_TIME_VR}\" causality=\"independent\" variability=\"continuous\"{unit_s} description=\"simulation time\"/>"
        );
        let dimension = arrays.map(|a| format!("<Dimension valueReference=\"{}\"/>", a.value_reference));
        if let Some(a) = arrays {
            let _ = writeln!(
                x,
                "    <UInt64 name=\"{}\" valueReference=\"{}\" causality=\"structuralParameter\" variability=\"fixed\" start=\"1\" min=\"1\" max=\"{FMI3_MAX_STATIONS}\" \
                 description=\"number of stations: the size of every array variable (set in Configuration Mode)\"/>",
                xml_escape(&a.dimension),
                a.value_reference
            );
        }
        for (i, v) in vars.iter().enumerate() {
            let Some((ty, a)) = v.typed() else { unreachable!("checked above") };
            // FMI 2.0 type -> FMI 3.0 element (docs/fmi3.md, Variables).
            let tag = match ty {
                "Real" => "Float64",
                "Integer" => "Int32",
                t => t,
            };
            let _ = write!(x, "    <{tag} name=\"{}\" valueReference=\"{}\"", xml_escape(&v.name), v.value_reference);
            attr(&mut x, "description", &v.description);
            attr(&mut x, "causality", &v.causality);
            attr(&mut x, "variability", &v.variability);
            attr(&mut x, "initial", &v.initial);
            attr(&mut x, "declaredType", &a.declared_type);
            attr(&mut x, "unit", &a.unit);
            attr(&mut x, "displayUnit", &a.display_unit);
            attr(&mut x, "min", &a.min);
            attr(&mut x, "max", &a.max);
            attr(&mut x, "nominal", &a.nominal);
            if tag != "String" {
                attr(&mut x, "start", &a.start);
            }
            if let Some(d) = a.derivative {
                let state = vars.get(d.wrapping_sub(1)).unwrap_or_else(|| fail(file, format!("{}: bad derivative {d}", v.name)));
                let _ = write!(x, " derivative=\"{}\"", state.value_reference);
            }
            let mut children = String::new();
            if per_station[i] {
                children.push_str(dimension.as_deref().unwrap_or(""));
            }
            if let (Some(s), "String") = (&a.start, tag) {
                let _ = write!(children, "<Start value=\"{}\"/>", xml_escape(s));
            }
            if children.is_empty() {
                let _ = writeln!(x, "/>");
            } else {
                let _ = writeln!(x, ">{children}</{tag}>");
            }
        }
        for (vr, name, description) in events {
            let _ = writeln!(
                x,
                "    <Float64 name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"local\" variability=\"continuous\" initial=\"calculated\"{}",
                xml_escape(name),
                xml_escape(description),
                match &dimension {
                    Some(d) => format!(">{d}</Float64>"),
                    None => "/>".into(),
                }
            );
        }
        let _ = writeln!(x, "  </ModelVariables>");
        let _ = writeln!(x, "  <ModelStructure>");
        let vr_of = |index: usize| -> u32 {
            vars.get(index.wrapping_sub(1)).map(|v| v.value_reference).unwrap_or_else(|| fail(file, format!("no variable {index}")))
        };
        let deps = |u: &Unknown| -> String {
            match &u.dependencies {
                None => String::new(),
                Some(d) => {
                    let list: Vec<String> = d
                        .split_whitespace()
                        .map(|t| vr_of(t.parse().unwrap_or_else(|_| fail(file, format!("bad dependency {t}")))).to_string())
                        .collect();
                    format!(" dependencies=\"{}\"", list.join(" "))
                }
            }
        };
        let ms = &fmd.model_structure;
        for u in ms.outputs.iter().flat_map(|o| o.unknowns.iter()) {
            let _ = writeln!(x, "    <Output valueReference=\"{}\"{}/>", vr_of(u.index), deps(u));
        }
        for u in ms.derivatives.iter().flat_map(|o| o.unknowns.iter()) {
            let _ = writeln!(x, "    <ContinuousStateDerivative valueReference=\"{}\"{}/>", vr_of(u.index), deps(u));
        }
        for u in ms.initial_unknowns.iter().flat_map(|o| o.unknowns.iter()) {
            let _ = writeln!(x, "    <InitialUnknown valueReference=\"{}\"{}/>", vr_of(u.index), deps(u));
        }
        for (vr, _, _) in events {
            let _ = writeln!(x, "    <EventIndicator valueReference=\"{vr}\"/>");
        }
        let _ = writeln!(x, "  </ModelStructure>");
        let _ = writeln!(x, "</fmiModelDescription>");
        x
    }
}

/// The Rust constant of a variable name: upper case, anything not alphanumeric an
/// underscore, none leading or trailing (`der(lift_stall_rate)` -> `DER_LIFT_STALL_RATE`).
fn const_name(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect();
    s.trim_matches('_').to_string()
}

/// `DynamicStall` -> `dynamic_stall`: the Rust module of a model identifier.
fn snake(s: &str) -> String {
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if ch.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(ch.to_ascii_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}

/// The FMUs of this crate: one folder per FMU under `modelDescription/`, named by its
/// model identifier and holding `modelDescription.xml` (and optionally `documentation/`
/// and `resources/`). This is the one list of FMUs; everything else derives from it.
fn fmu_folders() -> Vec<(String, std::path::PathBuf)> {
    let root = Path::new("modelDescription");
    let mut found = Vec::new();
    let entries = std::fs::read_dir(root).unwrap_or_else(|e| fail(root, format!("cannot list: {e}")));
    for entry in entries {
        let path = entry.unwrap_or_else(|e| fail(root, format!("cannot list: {e}"))).path();
        if !path.is_dir() {
            fail(&path, "only one folder per FMU belongs in modelDescription/".into());
        }
        let id = path.file_name().and_then(|n| n.to_str()).unwrap_or_else(|| fail(&path, "not UTF-8".into())).to_string();
        found.push((id, path.join("modelDescription.xml")));
    }
    found.sort();
    found
}

fn main() {
    let mut out = String::new();
    let mut models = String::new();
    let mut entries = Vec::new();
    println!("cargo:rerun-if-changed=modelDescription");
    // scripts/build-fmu names the library it packages (`libdynamic_stall-<hash>.so`, the name
    // the FMUs' small front libraries depend on; docs/performance.md, "Two builds in one FMU").
    println!("cargo:rerun-if-env-changed=DYNAMIC_STALL_SONAME");
    if let Ok(soname) = std::env::var("DYNAMIC_STALL_SONAME") {
        if soname.is_empty() || !soname.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c)) {
            eprintln!("build.rs: DYNAMIC_STALL_SONAME = {soname:?}: not a library file name");
            std::process::exit(1);
        }
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,{soname}");
    }
    for (id, file) in fmu_folders() {
        println!("cargo:rerun-if-changed={}", file.display());
        let module = snake(&id);
        let identifier = generate(&file, &module, &mut out);
        if identifier != id {
            fail(&file, format!("modelIdentifier {identifier} differs from its folder name {id}"));
        }
        entries.push((id, module));
    }
    let _ = writeln!(models, "// Generated by build.rs from the folders of modelDescription/.");
    let _ = writeln!(models, "/// The description of every FMU this binary serves, in folder order.");
    let _ = writeln!(models, "pub static DESCRIPTIONS: &[&crate::model::Description] = &[");
    for (_, module) in &entries {
        let _ = writeln!(models, "    &crate::variables::{module}::DESCRIPTION,");
    }
    let _ = writeln!(models, "];");
    let _ = writeln!(models, "/// The FMI 3.0 view of every FMU, in the same order.");
    let _ = writeln!(models, "pub static FMI3_DESCRIPTIONS: &[&crate::model::Fmi3Description] = &[");
    for (_, module) in &entries {
        let _ = writeln!(models, "    &crate::variables::{module}::FMI3,");
    }
    let _ = writeln!(models, "];");
    let _ = writeln!(models, "/// A new instance of the model whose GUID is `guid` (module `models::<snake id>`, type `<id>`).");
    let _ = writeln!(models, "fn create_generated(guid: &str) -> Option<Box<dyn crate::model::Model>> {{");
    for (id, module) in &entries {
        let _ = writeln!(
            models,
            "    if guid == crate::variables::{module}::GUID {{ return Some(Box::new({module}::{id}::new())); }}"
        );
    }
    let _ = writeln!(models, "    None\n}}");
    let dir = std::env::var("OUT_DIR").expect("OUT_DIR");
    std::fs::write(Path::new(&dir).join("variables.rs"), out).expect("write generated variables");
    std::fs::write(Path::new(&dir).join("models.rs"), models).expect("write generated model list");
    println!("cargo:rerun-if-changed=build.rs");
}
