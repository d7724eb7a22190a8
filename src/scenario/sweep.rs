//! `[[sweep]]` tables: a family of domains that vary one field of a `base` domain.
//!
//! ```toml
//! [[sweep]]
//! name = "angle-{value}"                 # {value} is replaced by each value
//! vary = "paths.intersect_angle_deg"     # dotted path of the field in the domain
//! range = { from = 10, to = 150, step = 20 }   # or: values = [10, 30, ...]
//! unit = "mph"                           # optional: numbers become "<v> mph" strings
//! [sweep.base]
//! ...                                    # a full domain, without `name`
//! ```
use toml::Value;

type E = (String, String);

fn e(field: &str, msg: impl Into<String>) -> E {
    (field.to_string(), msg.into())
}

/// Expands one sweep table into `(name, raw domain table)` pairs.
pub fn expand(s: &Value) -> Result<Vec<(String, Value)>, E> {
    let t = s.as_table().ok_or_else(|| e("sweep", "must be a table"))?;
    for k in t.keys() {
        if !["name", "vary", "values", "range", "unit", "base"].contains(&k.as_str()) {
            return Err(e(k, "unknown sweep key (expected name, vary, values, range, unit, base)"));
        }
    }
    let name = t.get("name").and_then(Value::as_str).ok_or_else(|| e("name", "missing field `name`"))?;
    if !name.contains("{value}") {
        return Err(e("name", "must contain {value} so that each member has its own name"));
    }
    let vary = t.get("vary").and_then(Value::as_str).ok_or_else(|| e("vary", "missing field `vary`"))?;
    let base = t.get("base").and_then(Value::as_table).ok_or_else(|| e("base", "missing [sweep.base] table"))?;
    if base.contains_key("name") {
        return Err(e("base.name", "the base has no name; members are named by the sweep's `name`"));
    }
    let values: Vec<Value> = match (t.get("values"), t.get("range")) {
        (Some(v), None) => v.as_array().cloned().ok_or_else(|| e("values", "must be an array"))?,
        (None, Some(r)) => {
            let num = |k: &str| {
                r.get(k)
                    .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                    .ok_or_else(|| e(&format!("range.{k}"), "missing or not a number"))
            };
            let (from, to, step) = (num("from")?, num("to")?, num("step")?);
            if step <= 0.0 || to < from {
                return Err(e("range", format!("needs from <= to and step > 0, got from {from}, to {to}, step {step}")));
            }
            let n = ((to - from) / step + 1e-9).floor() as usize + 1;
            if n > 1000 {
                return Err(e("range", format!("expands to {n} members (at most 1000)")));
            }
            (0..n).map(|i| from + step * i as f64).map(|x| if x.fract() == 0.0 { Value::Integer(x as i64) } else { Value::Float(x) }).collect()
        }
        _ => return Err(e("values", "give exactly one of `values` or `range`")),
    };
    if values.is_empty() {
        return Err(e("values", "is empty"));
    }
    let unit = t.get("unit").map(|u| u.as_str().ok_or_else(|| e("unit", "must be a string"))).transpose()?;
    let mut out = Vec::with_capacity(values.len());
    for v in values {
        let label = match &v {
            Value::String(s) => s.replace(' ', ""),
            Value::Integer(i) => i.to_string(),
            Value::Float(f) => format!("{f}"),
            other => other.to_string(),
        };
        let v = match (unit, &v) {
            (Some(u), Value::Integer(i)) => Value::String(format!("{i} {u}")),
            (Some(u), Value::Float(f)) => Value::String(format!("{f} {u}")),
            _ => v,
        };
        let mut d = base.clone();
        set_dotted(&mut d, vary, v).map_err(|m| e("vary", m))?;
        let member = name.replace("{value}", &label).replace('/', "per");
        d.insert("name".into(), Value::String(member.clone()));
        out.push((member, Value::Table(d)));
    }
    Ok(out)
}

fn set_dotted(t: &mut toml::Table, path: &str, v: Value) -> Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().ok_or("empty path")?;
    let mut cur = t;
    for p in parts {
        cur = cur
            .get_mut(p)
            .and_then(Value::as_table_mut)
            .ok_or_else(|| format!("'{path}': the base has no table '{p}'"))?;
    }
    if !cur.contains_key(last) {
        return Err(format!("'{path}': the base has no field '{last}' to vary"));
    }
    cur.insert(last.to_string(), v);
    Ok(())
}
