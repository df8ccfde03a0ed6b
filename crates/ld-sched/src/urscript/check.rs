//! A small URScript grammar check for the tests: what a controller needs of a program sent to
//! port 30001/30002 or loaded from a file, as far as the writer of [`super`] uses the language.
//!
//! - `def NAME():` in column 1 is the first line and `end` in column 1 the last; nothing
//!   outside (blank lines aside);
//! - blocks balance: `def`, `thread`, `if` (with `elif` / `else`) and `while` each open one
//!   closed by `end`; `elif` / `else` only right inside an `if`;
//! - quotes close and brackets balance on every line;
//! - only known functions are called: [`BUILTINS`] and the program's own `def`s and
//!   `thread`s.
//!
//! It counts the motion statements (`movel`, `movej`, `movep`, `movec`).

use std::collections::BTreeSet;

/// The controller's functions the writer calls.
pub(crate) const BUILTINS: &[&str] = &[
    "movel",
    "movej",
    "movep",
    "get_inverse_kin",
    "get_actual_joint_positions",
    "norm",
    "set_tcp",
    "set_payload",
    "set_tool_digital_out",
    "sleep",
    "socket_open",
    "socket_close",
    "socket_send_line",
    "socket_read_ascii_float",
    "popup",
    "sync",
    "str_cat",
    "to_str",
];

/// Statement keywords that may be followed by `(` without being a call.
const KEYWORDS: &[&str] = &[
    "if", "elif", "else", "while", "not", "and", "or", "return", "global", "local", "run", "kill",
    "halt", "end", "def", "thread", "True", "False",
];

/// The motion functions.
const MOTIONS: &[&str] = &["movel", "movej", "movep", "movec"];

/// What a program holds.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct Stats {
    /// Motion statements.
    pub motions: usize,
    /// Of them `movel`.
    pub movel: usize,
    /// Of them `movej`.
    pub movej: usize,
    /// `ld_sync(...)` calls.
    pub syncs: usize,
    /// Every function called.
    pub called: BTreeSet<String>,
}

/// The code of a line without its comment, or an error if a quote does not close.
fn code(line: &str) -> Result<&str, String> {
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '#' if !quoted => return Ok(&line[..i]),
            _ => {}
        }
    }
    if quoted {
        Err("a quote does not close".into())
    } else {
        Ok(line)
    }
}

/// The identifiers directly followed by `(` outside quotes, and whether the brackets balance.
fn calls(code: &str) -> Result<Vec<&str>, String> {
    let mut out = Vec::new();
    let mut stack: Vec<char> = Vec::new();
    let mut quoted = false;
    let mut ident_start: Option<usize> = None;
    for (i, c) in code.char_indices() {
        if quoted {
            quoted = c != '"';
            continue;
        }
        let word = c.is_ascii_alphanumeric() || c == '_';
        if word {
            ident_start.get_or_insert(i);
            continue;
        }
        let ident = ident_start.take().map(|s| &code[s..i]);
        match c {
            '"' => quoted = true,
            '(' | '[' => {
                if c == '('
                    && let Some(w) = ident.filter(|w| !w.starts_with(|d: char| d.is_ascii_digit()))
                {
                    out.push(w);
                }
                stack.push(c);
            }
            ')' | ']' => {
                let open = if c == ')' { '(' } else { '[' };
                if stack.pop() != Some(open) {
                    return Err(format!("an unmatched {c:?}"));
                }
            }
            _ => {}
        }
    }
    if stack.is_empty() {
        Ok(out)
    } else {
        Err("a bracket does not close".into())
    }
}

/// The kind of block a line opens, and the name a `def` / `thread` defines.
fn opens(code: &str) -> Option<(&'static str, Option<&str>)> {
    fn name(rest: &str) -> Option<&str> {
        rest.split('(').next().map(str::trim)
    }
    if !code.ends_with(':') {
        return None;
    }
    for kw in ["def", "thread", "if", "elif", "while"] {
        if let Some(rest) = code.strip_prefix(kw).filter(|r| r.starts_with(' ')) {
            let n = matches!(kw, "def" | "thread").then(|| name(rest)).flatten();
            return Some((kw, n));
        }
    }
    (code == "else:").then_some(("else", None))
}

/// Checks `text` (see the module's rules): its [`Stats`], or the first problem with its line.
pub(crate) fn check(text: &str) -> Result<Stats, String> {
    let lines: Vec<&str> = text.lines().collect();
    let last = lines
        .iter()
        .rposition(|l| !l.trim().is_empty())
        .ok_or("an empty program")?;
    let first = lines.iter().position(|l| !l.trim().is_empty()).unwrap_or(0);
    if !(lines[first].starts_with("def ") && lines[first].trim_end().ends_with("():")) {
        return Err(format!(
            "line {}: the first line must be `def NAME():` in column 1",
            first + 1
        ));
    }
    if lines[last] != "end" {
        return Err(format!(
            "line {}: the last line must be `end` in column 1",
            last + 1
        ));
    }
    let mut stack: Vec<&str> = Vec::new();
    let mut defined: BTreeSet<&str> = BTreeSet::new();
    let mut stats = Stats::default();
    let mut called: Vec<(usize, &str)> = Vec::new();
    for (i, raw) in lines.iter().enumerate().take(last + 1).skip(first) {
        let at = |e: String| format!("line {}: {e}: {raw:?}", i + 1);
        let c = code(raw).map_err(at)?.trim();
        if c.is_empty() {
            continue;
        }
        if i > first && stack.is_empty() {
            return Err(at("a statement after the program's end".into()));
        }
        let header = matches!(opens(c), Some(("def" | "thread", _)));
        // a def's or thread's own name is not a call
        for f in calls(c).map_err(at)?.into_iter().skip(usize::from(header)) {
            called.push((i, f));
        }
        if let Some(f) = c.split('(').next().filter(|f| MOTIONS.contains(f)) {
            stats.motions += 1;
            stats.movel += usize::from(f == "movel");
            stats.movej += usize::from(f == "movej");
        }
        stats.syncs += usize::from(c.starts_with("ld_sync("));
        match opens(c) {
            Some((kind @ ("elif" | "else"), _)) => match stack.last_mut() {
                Some(top) if matches!(*top, "if" | "elif") => *top = kind,
                _ => return Err(at("`elif` / `else` outside an `if`".into())),
            },
            Some((kind, name)) => {
                if matches!(kind, "def" | "thread") && i > first && raw.starts_with(kind) {
                    return Err(at("a second program in column 1".into()));
                }
                if let Some(n) = name {
                    defined.insert(n);
                }
                stack.push(kind);
            }
            None if c == "end" && stack.pop().is_none() => {
                return Err(at("`end` without a block".into()));
            }
            None => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(format!("the file ends inside a `{open}` block"));
    }
    for (i, f) in called {
        if KEYWORDS.contains(&f) {
            continue;
        }
        if !(BUILTINS.contains(&f) || defined.contains(f)) {
            return Err(format!(
                "line {}: `{f}` is neither a known function nor defined",
                i + 1
            ));
        }
        stats.called.insert(f.to_owned());
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "def p():\n  # a note (with a \"quote)\n  global x = 0\n  def f(a):\n    if a > 1:\n      x = 1\n    elif a > 0:\n      x = 2\n    else:\n      x = 3\n    end\n  end\n  thread t():\n    while True:\n      sync()\n    end\n  end\n  h = run t()\n  f(to_str(1))\n  movel(p[0, 0, 0.1, 0, 0, 0], a=0.5, v=0.1, r=0)\n  movej([0, 0, 0, 0, 0, 0], a=1, v=1)\n  kill h\nend\n";

    #[test]
    fn a_good_program_passes_with_its_counts() {
        let s = check(GOOD).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((s.motions, s.movel, s.movej, s.syncs), (2, 1, 1, 0));
        let called: Vec<&str> = s.called.iter().map(String::as_str).collect();
        assert_eq!(called, ["f", "movej", "movel", "sync", "t", "to_str"]);
    }

    #[test]
    fn broken_programs_fail() {
        let cases = [
            (
                GOOD.replacen("    end\n  end\n", "    end\n", 1),
                "ends inside",
            ),
            (
                GOOD.replacen("  kill h\n", "  kill h\n  end\n", 1),
                "after the program",
            ),
            (GOOD.replacen("sync()", "sleepy()", 1), "`sleepy`"),
            (GOOD.replacen("to_str(1)", "to_str(1", 1), "bracket"),
            (GOOD.replacen("x = 1", "x = \"1", 1), "quote"),
            (format!("# note\n{GOOD}"), "first line"),
            (format!("{GOOD}p()\n"), "last line"),
            (
                format!("{GOOD}def q():\n  sync()\nend\n"),
                "after the program",
            ),
            (
                GOOD.replacen("    if a > 1:", "    while a > 1:", 1),
                "outside an `if`",
            ),
            ("def p():\n  ld_sync(1, 0)\nend\n".to_owned(), "`ld_sync`"),
        ];
        for (text, needle) in cases {
            match check(&text) {
                Ok(_) => panic!("passed: {text}"),
                Err(e) => assert!(e.contains(needle), "{needle:?} not in {e:?}"),
            }
        }
    }
}
