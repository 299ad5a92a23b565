//! Plain-text tables: every column but the last padded to its widest cell.

/// The lines of `rows` (cells of equal count per row): each column but the
/// last padded to its widest cell (in characters) and two spaces, the last
/// as it is.
pub fn lines<S: AsRef<str>>(rows: &[Vec<S>]) -> Vec<String> {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns.saturating_sub(1))
        .map(|i| rows.iter().filter_map(|r| r.get(i)).map(|c| c.as_ref().chars().count()).max().unwrap_or(0))
        .collect();
    rows.iter()
        .map(|row| {
            let mut text = String::new();
            for (i, cell) in row.iter().enumerate() {
                let cell = cell.as_ref();
                match widths.get(i) {
                    Some(&w) => text.push_str(&format!("{cell:<w$}  ")),
                    None => text.push_str(cell),
                }
            }
            text
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::lines;

    #[test]
    fn columns_line_up_after_the_widest_cell() {
        let rows =
            vec![vec!["name", "wheels", "description"], vec!["a-long-name", "3", "x"], vec!["é", "4", "y"]];
        assert_eq!(
            lines(&rows),
            ["name         wheels  description", "a-long-name  3       x", "é            4       y"]
        );
    }
}
