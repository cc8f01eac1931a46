//! Plain-text trajectories: a list of body-frame motion commands (the seed's "definition of
//! trajectories").
//!
//! # Format (`*.traj`)
//! ```text
//! # A comment runs to the end of the line; blank lines are ignored.
//! 0.05 0 0            # one command: dx_m dy_m dyaw_deg (forward, left, counter-clockwise)
//! 0 0 15              # turn 15 degrees left in place
//! 20x 0.05 0 0        # the same command 20 times ("20 x 0.05 0 0" also works)
//! repeat 2 {          # a block repeated 2 times; blocks nest
//!     10x 0.05 0 0
//!     6x 0 0 15
//! }
//! ```
//! Each command is one time step: translate by (dx, dy) in the body frame, then rotate by dyaw
//! ([`MotionCommand::apply`]). Translations are in metres, the rotation in degrees (converted to
//! radians on parsing). Errors name the file, the line and the column of the offending token.

use crate::error::SimError;
use slam_core::MotionCommand;
use std::path::{Path, PathBuf};

/// Upper bound on the number of commands a file may expand to (guards against `1000000x` typos).
pub const MAX_COMMANDS: usize = 10_000_000;

/// A sequence of motion commands, one per time step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// The commands in order.
    pub commands: Vec<MotionCommand>,
}

impl Trajectory {
    /// Reads and parses a trajectory file.
    pub fn load(path: &Path) -> Result<Trajectory, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io { path: path.to_owned(), source })?;
        Self::parse(&text, path)
    }

    /// Parses trajectory text; `path` is only used in error messages.
    pub fn parse(text: &str, path: &Path) -> Result<Trajectory, SimError> {
        let err = |line: usize, column: usize, message: String| SimError::Parse {
            path: PathBuf::from(path),
            line,
            column,
            message,
        };
        // Stack of open blocks: (repeat count, commands so far, line of the `repeat`).
        let mut stack: Vec<(usize, Vec<MotionCommand>, usize)> = vec![(1, Vec::new(), 0)];
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let content = raw.split('#').next().unwrap_or("");
            let tokens: Vec<(usize, &str)> = tokenize(content);
            if tokens.is_empty() {
                continue;
            }
            let col = |k: usize| tokens.get(k).map_or(content.len() + 1, |t| t.0 + 1);
            if tokens[0].1 == "repeat" {
                let (n_tok, brace) = (tokens.get(1), tokens.get(2));
                let n = n_tok
                    .and_then(|t| t.1.parse::<usize>().ok())
                    .ok_or_else(|| err(line_no, col(1), "expected `repeat N {`".into()))?;
                if brace.map(|t| t.1) != Some("{") || tokens.len() > 3 {
                    return Err(err(line_no, col(2), "expected `{` after `repeat N`".into()));
                }
                stack.push((n, Vec::new(), line_no));
                continue;
            }
            if tokens[0].1 == "}" {
                if tokens.len() > 1 {
                    return Err(err(line_no, col(1), "unexpected text after `}`".into()));
                }
                if stack.len() == 1 {
                    return Err(err(line_no, col(0), "`}` without a matching `repeat`".into()));
                }
                let (n, body, _) = stack.pop().unwrap_or_default();
                let top = &mut stack.last_mut().expect("root block").1;
                if top.len() + body.len().saturating_mul(n) > MAX_COMMANDS {
                    return Err(err(line_no, col(0), format!("more than {MAX_COMMANDS} commands")));
                }
                for _ in 0..n {
                    top.extend_from_slice(&body);
                }
                continue;
            }
            // Optional repeat prefix: "Nx" or "N x".
            let (count, first) = repeat_prefix(&tokens).unwrap_or((1, 0));
            let nums = &tokens[first..];
            if nums.len() != 3 {
                return Err(err(
                    line_no,
                    col(first),
                    format!("expected `dx_m dy_m dyaw_deg` (3 numbers), found {} token(s)", nums.len()),
                ));
            }
            let mut v = [0.0; 3];
            for (k, (c, t)) in nums.iter().enumerate() {
                v[k] = t
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| err(line_no, c + 1, format!("`{t}` is not a finite number")))?;
            }
            let top = &mut stack.last_mut().expect("root block").1;
            if top.len().saturating_add(count) > MAX_COMMANDS {
                return Err(err(line_no, col(0), format!("more than {MAX_COMMANDS} commands")));
            }
            let cmd = MotionCommand::new(v[0], v[1], v[2].to_radians());
            top.extend(std::iter::repeat_n(cmd, count));
        }
        if stack.len() > 1 {
            let line = stack.last().map_or(0, |b| b.2);
            return Err(err(line, 1, "`repeat` block is never closed with `}`".into()));
        }
        let commands = stack.pop().map(|b| b.1).unwrap_or_default();
        Ok(Trajectory { commands })
    }

    /// Number of commands.
    pub fn len(&self) -> usize {
        self.commands.len()
    }

    /// Whether there are no commands.
    pub fn is_empty(&self) -> bool {
        self.commands.is_empty()
    }

    /// Exactly `steps` commands, starting over from the first when the trajectory is shorter.
    /// An empty trajectory yields nothing.
    pub fn cycle(&self, steps: usize) -> impl Iterator<Item = MotionCommand> + '_ {
        self.commands.iter().copied().cycle().take(steps)
    }

    /// Writes the trajectory in the text format (one command per line, no repeats).
    pub fn to_text(&self) -> String {
        let mut s = String::from("# dx_m dy_m dyaw_deg\n");
        for c in &self.commands {
            s.push_str(&format!("{} {} {}\n", c.dx_m, c.dy_m, c.dyaw_rad.to_degrees()));
        }
        s
    }
}

/// Whitespace-separated tokens with their byte offsets.
fn tokenize(s: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, ch) in s.char_indices() {
        if ch.is_whitespace() {
            if let Some(st) = start.take() {
                out.push((st, &s[st..i]));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(st) = start {
        out.push((st, &s[st..]));
    }
    out
}

/// Recognises `Nx ...` and `N x ...`; returns (count, index of the first number token).
fn repeat_prefix(tokens: &[(usize, &str)]) -> Option<(usize, usize)> {
    let t0 = tokens[0].1;
    if let Some(n) = t0.strip_suffix('x').and_then(|n| n.parse::<usize>().ok()) {
        return Some((n, 1));
    }
    if tokens.len() > 1 && tokens[1].1 == "x" {
        return t0.parse::<usize>().ok().map(|n| (n, 2));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Trajectory, SimError> {
        Trajectory::parse(s, Path::new("t.traj"))
    }

    #[test]
    fn commands_repeats_and_blocks() {
        let t = parse(
            "# hi\n\n0.05 0 0\n3x 0.1 0 0 # c\n2 x 0 0 90\nrepeat 2 {\n repeat 2 {\n  0 0.01 0\n }\n 0 0 -1\n}\n",
        )
        .unwrap();
        assert_eq!(t.len(), 1 + 3 + 2 + 2 * (2 + 1));
        assert_eq!(t.commands[0], MotionCommand::new(0.05, 0.0, 0.0));
        assert!((t.commands[4].dyaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(t.commands[6].dy_m, 0.01);
        assert!((t.commands[8].dyaw_rad + 1f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse("0 0 0\n0.1 zero 0\n").unwrap_err().to_string();
        assert_eq!(e, "t.traj:2:5: `zero` is not a finite number");
        let e = parse("0 0\n").unwrap_err().to_string();
        assert!(e.starts_with("t.traj:1:1: expected"), "{e}");
        let e = parse("\nrepeat 2 {\n0 0 0\n").unwrap_err().to_string();
        assert!(e.starts_with("t.traj:2:1:") && e.contains("never closed"), "{e}");
        let e = parse("}\n").unwrap_err().to_string();
        assert!(e.starts_with("t.traj:1:1:"), "{e}");
        assert!(parse("99999999999x 0 0 0").is_err());
    }

    #[test]
    fn cycle_loops() {
        let t = parse("1 0 0\n2 0 0\n").unwrap();
        let xs: Vec<f64> = t.cycle(5).map(|c| c.dx_m).collect();
        assert_eq!(xs, vec![1.0, 2.0, 1.0, 2.0, 1.0]);
        assert_eq!(Trajectory::default().cycle(3).count(), 0);
        let back = parse(&t.to_text()).unwrap();
        assert_eq!(back, t);
    }
}
