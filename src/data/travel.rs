//! Streaming reader of `travel_times.json`: `{route: {from_stop: {to_stop: seconds}}}`.
//!
//! The full challenge's file is about 4 GB, so it is read one route at a time by a tokenizer
//! built for this one shape (no generic JSON tree): a large buffer, stop-id keys compared
//! against the previous row's key order (rows almost always repeat it), and a fast float
//! parser (exact for up to 15 significant digits, `str::parse` otherwise). `NaN` and `null`
//! entries are accepted and become `f64::NAN`; a missing entry is `NAN` too. Judging such
//! gaps is the caller's business ([`RouteTravelTimes::missing_off_diagonal`]).

use super::error::DataError;
use std::collections::HashMap;
use std::io::Read;

/// One route's matrix as the file gives it, before it is matched to the route's stops.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteTravelTimes {
    pub route_id: String,
    /// The from-stop keys in file order; row and column `i` of `times` are `stops[i]`.
    pub stops: Vec<String>,
    /// `stops.len()²` seconds, row-major; `NAN` where the file has `NaN`, `null` or no entry.
    pub times: Vec<f64>,
    /// To-stop keys that have no row of their own (their entries are dropped).
    pub extra_columns: Vec<String>,
    /// From-stop keys that appear more than once (only the first row is kept).
    pub duplicate_rows: Vec<String>,
}

impl RouteTravelTimes {
    pub fn len(&self) -> usize {
        self.stops.len()
    }

    pub fn is_empty(&self) -> bool {
        self.stops.is_empty()
    }

    /// Seconds from row `i` to column `j`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.times[i * self.stops.len() + j]
    }

    /// True when every to-stop has a row and no row repeats: the keys form a square.
    pub fn is_square(&self) -> bool {
        self.extra_columns.is_empty() && self.duplicate_rows.is_empty()
    }

    /// The off-diagonal entries that are missing or not a number, and the first of them.
    pub fn missing_off_diagonal(&self) -> (usize, Option<(usize, usize)>) {
        let n = self.stops.len();
        let mut count = 0;
        let mut first = None;
        for (k, value) in self.times.iter().enumerate() {
            if value.is_nan() && k / n != k % n {
                count += 1;
                first.get_or_insert((k / n, k % n));
            }
        }
        (count, first)
    }
}

/// Collects rows keyed by stop id into a square matrix. Shared by the tokenizer and
/// [`travel_times_from_value`].
#[derive(Default)]
struct MatrixBuilder {
    rows: Vec<String>,
    row_index: HashMap<String, usize>,
    duplicate_rows: Vec<String>,
    columns: Vec<Vec<u8>>,
    column_index: HashMap<Vec<u8>, usize>,
    /// Row r is `values[r * ..]` at `row_spans[r]`, as long as the columns known at its end.
    values: Vec<f64>,
    row_spans: Vec<(usize, usize)>,
    row_start: usize,
    skipping_row: bool,
}

impl MatrixBuilder {
    /// Starts a row; a duplicate from-stop is recorded and its row ignored.
    fn start_row(&mut self, from: String) {
        self.row_start = self.values.len();
        self.skipping_row = self.row_index.contains_key(&from);
        if self.skipping_row {
            self.duplicate_rows.push(from);
            return;
        }
        self.row_index.insert(from.clone(), self.rows.len());
        self.rows.push(from);
        // Rows usually have every known column: make room once, not per entry.
        self.values
            .resize(self.row_start + self.columns.len(), f64::NAN);
    }

    /// Sets the entry for column `to`, the `position`-th key of its row.
    #[inline]
    fn set(&mut self, to: &[u8], position: usize, value: f64) {
        if self.skipping_row {
            return;
        }
        let column = match self.columns.get(position) {
            Some(expected) if expected.as_slice() == to => position,
            _ => self.column_of(to),
        };
        let at = self.row_start + column;
        if at >= self.values.len() {
            self.values.resize(at + 1, f64::NAN);
        }
        self.values[at] = value;
    }

    fn column_of(&mut self, to: &[u8]) -> usize {
        if let Some(&column) = self.column_index.get(to) {
            return column;
        }
        let column = self.columns.len();
        self.columns.push(to.to_vec());
        self.column_index.insert(to.to_vec(), column);
        column
    }

    fn end_row(&mut self) {
        if self.skipping_row {
            self.values.truncate(self.row_start);
            return;
        }
        let width = self.columns.len();
        if self.row_spans.is_empty() {
            // The first row tells the size: allocate the square once (no doubling slack
            // left in the matrices a caller keeps).
            self.values
                .reserve_exact((width * width).saturating_sub(self.values.len()));
        }
        self.values.resize(self.row_start + width, f64::NAN);
        self.row_spans.push((self.row_start, width));
    }

    fn finish(self, route_id: String) -> RouteTravelTimes {
        let n = self.rows.len();
        let row_of: Vec<Option<usize>> = self
            .columns
            .iter()
            .map(|c| {
                std::str::from_utf8(c)
                    .ok()
                    .and_then(|c| self.row_index.get(c).copied())
            })
            .collect();
        let in_row_order = self.columns.len() == n
            && row_of.iter().enumerate().all(|(c, r)| *r == Some(c))
            && self.row_spans.iter().all(|&(_, width)| width == n);
        let extra_columns = self
            .columns
            .iter()
            .zip(&row_of)
            .filter(|(_, row)| row.is_none())
            .map(|(c, _)| String::from_utf8_lossy(c).into_owned())
            .collect();
        let times = if in_row_order {
            let mut values = self.values;
            values.shrink_to_fit();
            values
        } else {
            let mut times = vec![f64::NAN; n * n];
            for (r, &(start, width)) in self.row_spans.iter().enumerate() {
                for (c, value) in self.values[start..start + width].iter().enumerate() {
                    if let Some(j) = row_of[c] {
                        times[r * n + j] = *value;
                    }
                }
            }
            times
        };
        RouteTravelTimes {
            route_id,
            stops: self.rows,
            times,
            extra_columns,
            duplicate_rows: self.duplicate_rows,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Start,
    BeforeRoute,
    InValue,
    Done,
}

/// Reads `travel_times.json` route by route; also an iterator of [`RouteTravelTimes`].
///
/// Memory: the buffer plus the route being read (about two copies of one matrix at worst).
pub struct TravelTimesReader<R> {
    inner: R,
    name: String,
    buf: Vec<u8>,
    pos: usize,
    end: usize,
    eof: bool,
    /// Bytes dropped from the front of `buf` so far (for offsets in errors).
    consumed: u64,
    state: State,
    route: Option<String>,
    /// While set, `fill` keeps `buf[mark..]` (a key borrowed across a refill).
    mark: Option<usize>,
}

type Result<T> = std::result::Result<T, DataError>;

/// Where a string token lies in the buffer (valid until the next refill).
struct Token {
    start: usize,
    end: usize,
    escaped: bool,
}

impl<R: Read> TravelTimesReader<R> {
    /// `name` labels errors (the path, or e.g. `travel_times.json`). Pass a decompressed
    /// reader (see [`crate::data::input::decompressed`]); no extra buffering is needed.
    pub fn new(inner: R, name: impl Into<String>) -> Self {
        TravelTimesReader {
            inner,
            name: name.into(),
            buf: vec![0; super::input::BUFFER_BYTES],
            pos: 0,
            end: 0,
            eof: false,
            consumed: 0,
            state: State::Start,
            route: None,
            mark: None,
        }
    }

    /// Uncompressed bytes consumed so far.
    pub fn bytes_read(&self) -> u64 {
        self.consumed + self.pos as u64
    }

    /// Advances to the next route and returns its id; then call [`Self::read_route`] or
    /// [`Self::skip_route`]. `None` at the end of the file.
    pub fn next_route_id(&mut self) -> Result<Option<String>> {
        match self.state {
            State::Done => return Ok(None),
            State::InValue => self.skip_route()?,
            State::Start => {
                self.expect(b'{')?;
                if self.next_non_ws()? == Some(b'}') {
                    return self.finish_file();
                }
            }
            State::BeforeRoute => match self.next_non_ws()? {
                Some(b',') => self.pos += 1,
                Some(b'}') => return self.finish_file(),
                _ => return Err(self.syntax("expected `,` or `}` after a route")),
            },
        }
        let token = self.string()?;
        let id = self.owned(&token)?;
        self.expect(b':')?;
        self.state = State::InValue;
        self.route = Some(id.clone());
        Ok(Some(id))
    }

    /// Reads the matrix of the route whose id [`Self::next_route_id`] just returned.
    pub fn read_route(&mut self) -> Result<RouteTravelTimes> {
        let route_id = self.take_route()?;
        let mut builder = MatrixBuilder::default();
        if !self.null_literal()? {
            self.object(|reader, from| {
                builder.start_row(from);
                let mut position = 0;
                reader.row(|to, value| {
                    builder.set(to, position, value);
                    position += 1;
                })?;
                builder.end_row();
                Ok(())
            })?;
        }
        self.state = State::BeforeRoute;
        self.route = None;
        Ok(builder.finish(route_id))
    }

    /// Skips the current route's value without parsing numbers.
    pub fn skip_route(&mut self) -> Result<()> {
        self.take_route()?;
        self.skip_value()?;
        self.state = State::BeforeRoute;
        self.route = None;
        Ok(())
    }

    fn take_route(&mut self) -> Result<String> {
        // The id stays in `self.route` while the value is read, for error messages.
        match (self.state, &self.route) {
            (State::InValue, Some(id)) => Ok(id.clone()),
            _ => Err(self.syntax("no route to read: call next_route_id first")),
        }
    }

    fn finish_file(&mut self) -> Result<Option<String>> {
        self.pos += 1;
        self.state = State::Done;
        match self.next_non_ws()? {
            None => Ok(None),
            Some(_) => Err(self.syntax("trailing characters after the top-level object")),
        }
    }

    fn syntax(&self, message: impl Into<String>) -> DataError {
        DataError::Syntax {
            source_name: self.name.clone(),
            offset: self.bytes_read(),
            route: self.route.clone(),
            message: message.into(),
        }
    }

    /// Moves unread bytes to the front and reads more; grows the buffer when it is full.
    /// Returns false at the end of input.
    fn fill(&mut self) -> Result<bool> {
        if self.eof {
            return Ok(false);
        }
        let keep = self.mark.map_or(self.pos, |mark| mark.min(self.pos));
        if keep > 0 {
            self.buf.copy_within(keep..self.end, 0);
            self.end -= keep;
            self.pos -= keep;
            self.consumed += keep as u64;
            self.mark = self.mark.map(|mark| mark - keep);
        }
        if self.end == self.buf.len() {
            self.buf.resize(self.buf.len() * 2, 0);
        }
        loop {
            match self.inner.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(false);
                }
                Ok(n) => {
                    self.end += n;
                    return Ok(true);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(DataError::io(&self.name, e)),
            }
        }
    }

    /// Makes at least `n` bytes available from `pos` unless the input ends first.
    fn ensure(&mut self, n: usize) -> Result<bool> {
        while self.end - self.pos < n {
            if !self.fill()? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Skips whitespace and returns the next byte without consuming it.
    #[inline]
    fn next_non_ws(&mut self) -> Result<Option<u8>> {
        loop {
            while self.pos < self.end {
                let b = self.buf[self.pos];
                if !matches!(b, b' ' | b'\n' | b'\r' | b'\t') {
                    return Ok(Some(b));
                }
                self.pos += 1;
            }
            if !self.fill()? {
                return Ok(None);
            }
        }
    }

    #[inline]
    fn expect(&mut self, byte: u8) -> Result<()> {
        if self.next_non_ws()? == Some(byte) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.syntax(format!("expected `{}`", byte as char)))
        }
    }

    /// Consumes `byte` if it comes next.
    #[inline]
    fn peek_is(&mut self, byte: u8) -> Result<bool> {
        if self.next_non_ws()? == Some(byte) {
            self.pos += 1;
            return Ok(true);
        }
        Ok(false)
    }

    /// A string token; the opening quote must come next (after whitespace).
    #[inline]
    fn string(&mut self) -> Result<Token> {
        // A key pinned by a row entry that failed to parse is released here.
        self.mark = None;
        if self.next_non_ws()? != Some(b'"') {
            return Err(self.syntax("expected a string"));
        }
        let mut i = 1;
        let mut escaped = false;
        loop {
            if self.pos + i >= self.end {
                if !self.fill()? {
                    return Err(self.syntax("unterminated string"));
                }
                continue;
            }
            match self.buf[self.pos + i] {
                b'"' => break,
                b'\\' => {
                    escaped = true;
                    i += 2;
                }
                _ => i += 1,
            }
        }
        let token = Token {
            start: self.pos + 1,
            end: self.pos + i,
            escaped,
        };
        self.pos += i + 1;
        Ok(token)
    }

    fn owned(&self, token: &Token) -> Result<String> {
        if token.escaped {
            return serde_json::from_slice(&self.buf[token.start - 1..token.end + 1])
                .map_err(|e| self.syntax(format!("bad string: {e}")));
        }
        String::from_utf8(self.buf[token.start..token.end].to_vec())
            .map_err(|_| self.syntax("string is not UTF-8"))
    }

    /// Consumes `null` or `NaN` if it comes next.
    fn null_literal(&mut self) -> Result<bool> {
        match self.next_non_ws()? {
            Some(b'n') => self.literal(b"null").map(|_| true),
            Some(b'N') => self.literal(b"NaN").map(|_| true),
            _ => Ok(false),
        }
    }

    fn literal(&mut self, word: &[u8]) -> Result<()> {
        if self.ensure(word.len())? && &self.buf[self.pos..self.pos + word.len()] == word {
            self.pos += word.len();
            return Ok(());
        }
        Err(self.syntax("unexpected literal"))
    }

    /// An object `{key: value, ...}` whose values `on_entry` reads.
    fn object(&mut self, mut on_entry: impl FnMut(&mut Self, String) -> Result<()>) -> Result<()> {
        self.expect(b'{')?;
        if self.peek_is(b'}')? {
            return Ok(());
        }
        loop {
            let token = self.string()?;
            let key = self.owned(&token)?;
            self.expect(b':')?;
            on_entry(self, key)?;
            match self.next_non_ws()? {
                Some(b',') => self.pos += 1,
                Some(b'}') => {
                    self.pos += 1;
                    return Ok(());
                }
                _ => return Err(self.syntax("expected `,` or `}`")),
            }
        }
    }

    /// One row `{to: seconds, ...}`: the hot loop, keys handed over as borrowed bytes.
    fn row(&mut self, mut on_entry: impl FnMut(&[u8], f64)) -> Result<()> {
        self.expect(b'{')?;
        if self.peek_is(b'}')? {
            return Ok(());
        }
        loop {
            let token = self.string()?;
            if token.escaped {
                let key = self.owned(&token)?;
                self.expect(b':')?;
                let value = self.number()?;
                on_entry(key.as_bytes(), value);
            } else {
                // The key is borrowed from the buffer: pin it so a refill keeps it, and
                // follow it when the refill shifts the buffer.
                self.mark = Some(token.start);
                let before = self.consumed;
                self.expect(b':')?;
                let value = self.number()?;
                self.mark = None;
                let shift = (self.consumed - before) as usize;
                on_entry(&self.buf[token.start - shift..token.end - shift], value);
            }
            match self.next_non_ws()? {
                Some(b',') => self.pos += 1,
                Some(b'}') => {
                    self.pos += 1;
                    return Ok(());
                }
                _ => return Err(self.syntax("expected `,` or `}` in a row")),
            }
        }
    }

    /// A travel time: a JSON number, `null` or `NaN` (both `NAN`).
    #[inline]
    fn number(&mut self) -> Result<f64> {
        match self.next_non_ws()? {
            Some(b'n' | b'N') => {
                self.null_literal()?;
                return Ok(f64::NAN);
            }
            Some(b'-' | b'0'..=b'9') => {}
            _ => return Err(self.syntax("expected a number")),
        }
        let mut len = 0;
        loop {
            while self.pos + len < self.end && is_number_byte(self.buf[self.pos + len]) {
                len += 1;
            }
            if self.pos + len < self.end || !self.fill()? {
                break;
            }
        }
        let text = &self.buf[self.pos..self.pos + len];
        match parse_f64(text) {
            Some(value) => {
                self.pos += len;
                Ok(value)
            }
            None => Err(self.syntax(format!("bad number `{}`", String::from_utf8_lossy(text)))),
        }
    }

    /// Skips one JSON value of any shape, strings and nesting respected.
    fn skip_value(&mut self) -> Result<()> {
        match self.next_non_ws()? {
            Some(b'{' | b'[') => {}
            Some(b'"') => return self.string().map(|_| ()),
            Some(b'n' | b'N') => return self.null_literal().map(|_| ()),
            Some(_) => return self.number().map(|_| ()),
            None => return Err(self.syntax("unexpected end of input")),
        }
        let (mut depth, mut in_string, mut escaped) = (0usize, false, false);
        loop {
            while self.pos < self.end {
                let b = self.buf[self.pos];
                self.pos += 1;
                if in_string {
                    if escaped {
                        escaped = false;
                    } else if b == b'\\' {
                        escaped = true;
                    } else if b == b'"' {
                        in_string = false;
                    }
                    continue;
                }
                match b {
                    b'"' => in_string = true,
                    b'{' | b'[' => depth += 1,
                    b'}' | b']' => {
                        depth -= 1;
                        if depth == 0 {
                            return Ok(());
                        }
                    }
                    _ => {}
                }
            }
            if !self.fill()? {
                return Err(self.syntax("unexpected end of input"));
            }
        }
    }
}

impl<R: Read> Iterator for TravelTimesReader<R> {
    type Item = Result<RouteTravelTimes>;

    /// Every route in file order; stops after the first error.
    fn next(&mut self) -> Option<Self::Item> {
        let result = match self.next_route_id() {
            Ok(None) => return None,
            Ok(Some(_)) => self.read_route(),
            Err(e) => Err(e),
        };
        if result.is_err() {
            self.state = State::Done;
        }
        Some(result)
    }
}

/// Calls `f` for every route whose id `wanted` accepts; the others are skipped unparsed.
pub fn for_each_travel_times<R: Read>(
    reader: &mut TravelTimesReader<R>,
    mut wanted: impl FnMut(&str) -> bool,
    mut f: impl FnMut(RouteTravelTimes) -> Result<()>,
) -> Result<()> {
    while let Some(id) = reader.next_route_id()? {
        if wanted(&id) {
            f(reader.read_route()?)?;
        } else {
            reader.skip_route()?;
        }
    }
    Ok(())
}

/// The same matrices from an already-parsed JSON value (routes in the value's key order).
pub fn travel_times_from_value(value: &serde_json::Value) -> Result<Vec<RouteTravelTimes>> {
    let shape = |message: String| DataError::Shape {
        source_name: "travel_times".into(),
        message,
    };
    let routes = value
        .as_object()
        .ok_or_else(|| shape("expected an object of routes".into()))?;
    let mut out = Vec::with_capacity(routes.len());
    for (route_id, rows) in routes {
        let mut builder = MatrixBuilder::default();
        if !rows.is_null() {
            let rows = rows
                .as_object()
                .ok_or_else(|| shape(format!("route {route_id}: expected an object of rows")))?;
            for (from, row) in rows {
                builder.start_row(from.clone());
                let row = row.as_object().ok_or_else(|| {
                    shape(format!("route {route_id}, row {from}: expected an object"))
                })?;
                for (position, (to, seconds)) in row.iter().enumerate() {
                    let seconds = match seconds {
                        serde_json::Value::Null => f64::NAN,
                        v => v.as_f64().ok_or_else(|| {
                            shape(format!("route {route_id}, {from} -> {to}: not a number"))
                        })?,
                    };
                    builder.set(to.as_bytes(), position, seconds);
                }
                builder.end_row();
            }
        }
        out.push(builder.finish(route_id.clone()));
    }
    Ok(out)
}

#[inline]
fn is_number_byte(b: u8) -> bool {
    matches!(b, b'0'..=b'9' | b'.' | b'-' | b'+' | b'e' | b'E')
}

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a JSON number. Clinger's fast path (a mantissa below 2^53 times an exact power of
/// ten, one correctly rounded operation) covers travel times; anything else goes to the
/// standard library's correctly rounded parser.
#[inline]
pub(crate) fn parse_f64(text: &[u8]) -> Option<f64> {
    let (negative, digits) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    let mut mantissa: u64 = 0;
    let mut count = 0;
    let mut exponent: i32 = 0;
    let mut i = 0;
    while i < digits.len() && digits[i].is_ascii_digit() {
        mantissa = mantissa.wrapping_mul(10) + u64::from(digits[i] - b'0');
        count += 1;
        i += 1;
    }
    if count == 0 {
        return None;
    }
    if i < digits.len() && digits[i] == b'.' {
        i += 1;
        let before = count;
        while i < digits.len() && digits[i].is_ascii_digit() {
            mantissa = mantissa.wrapping_mul(10) + u64::from(digits[i] - b'0');
            count += 1;
            exponent -= 1;
            i += 1;
        }
        if count == before {
            return None;
        }
    }
    if i < digits.len() || count > 15 {
        // An exponent, more digits than the fast path allows, or garbage.
        return std::str::from_utf8(text).ok()?.parse().ok();
    }
    let magnitude = mantissa as f64;
    let value = if exponent < 0 {
        magnitude / POW10[(-exponent) as usize]
    } else {
        magnitude
    };
    Some(if negative { -value } else { value })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &str) -> Result<Vec<RouteTravelTimes>> {
        TravelTimesReader::new(text.as_bytes(), "test").collect()
    }

    #[test]
    fn parses_floats_exactly() {
        for text in [
            "0",
            "0.0",
            "484.5",
            "-12.25",
            "1e3",
            "1.5E-2",
            "123456789.123456",
            "0.1",
        ] {
            let expected: f64 = text.parse().unwrap();
            assert_eq!(parse_f64(text.as_bytes()), Some(expected), "{text}");
        }
        for bad in ["", "-", "1.", ".5", "1.2.3", "1-2", "e5"] {
            assert_eq!(parse_f64(bad.as_bytes()), None, "{bad}");
        }
    }

    #[test]
    fn reads_square_routes_with_nan_and_null() {
        let routes = read_all(
            r#" { "r1" : {"A":{"A":0,"B":1.5},"B":{"A":2,"B":NaN}},
                 "r2":{"X":{"X":null}} } "#,
        )
        .unwrap();
        assert_eq!(routes.len(), 2);
        assert_eq!(routes[0].route_id, "r1");
        assert_eq!(routes[0].stops, vec!["A", "B"]);
        assert_eq!(&routes[0].times[..3], &[0.0, 1.5, 2.0]);
        assert!(routes[0].times[3].is_nan());
        assert!(routes[0].is_square());
        assert_eq!(routes[0].missing_off_diagonal(), (0, None));
        assert_eq!(routes[1].stops, vec!["X"]);
    }

    #[test]
    fn reorders_columns_and_reports_gaps_and_extra_keys() {
        let routes =
            read_all(r#"{"r":{"A":{"B":1,"A":0,"Z":9},"B":{"A":2},"A":{"A":5}}}"#).unwrap();
        let r = &routes[0];
        assert_eq!(r.stops, vec!["A", "B"]);
        assert_eq!(r.get(0, 1), 1.0);
        assert_eq!(r.get(1, 0), 2.0);
        assert_eq!(r.get(0, 0), 0.0, "the duplicate row A is ignored");
        assert_eq!(r.extra_columns, vec!["Z"]);
        assert_eq!(r.duplicate_rows, vec!["A"]);
        assert_eq!(r.missing_off_diagonal(), (0, None));
        let gap = read_all(r#"{"r":{"A":{"A":0},"B":{"A":1,"B":0}}}"#).unwrap();
        assert_eq!(gap[0].missing_off_diagonal(), (1, Some((0, 1))));
    }

    #[test]
    fn syntax_errors_name_offset_and_route() {
        let err = read_all(r#"{"r1":{"A":{"A":0}},"r2":{"A":{"A":x}}}"#).unwrap_err();
        match err {
            DataError::Syntax { offset, route, .. } => {
                assert_eq!(route.as_deref(), Some("r2"));
                assert_eq!(offset, 35);
            }
            other => panic!("{other}"),
        }
        assert!(read_all(r#"{"r1":{"A":{"A":0}}"#).is_err());
        assert!(read_all(r#"{"r1":{"A":{"A":0}}} x"#).is_err());
        assert!(read_all("").is_err());
        assert_eq!(read_all("{}").unwrap(), vec![]);
    }

    /// A reader that hands out 7 bytes at a time: tokens straddle every refill.
    struct Trickle<'a>(&'a [u8]);
    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.0.len().min(7).min(buf.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn skipping_and_small_reads_agree_with_whole_reads() {
        let text = r#"{"r1":{"A":{"A":0,"B":12.75},"B":{"A":3,"B":0}},"r\"2":{"C":{"C":NaN}},"r3":{"D":{"D":1e2}}}"#;
        let whole = read_all(text).unwrap();
        let mut reader = TravelTimesReader::new(Trickle(text.as_bytes()), "t");
        reader.buf = vec![0; 4];
        let mut kept = Vec::new();
        for_each_travel_times(
            &mut reader,
            |id| id != "r\"2",
            |r| {
                kept.push(r);
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(kept.len(), 2);
        assert_eq!(kept[0], whole[0]);
        assert_eq!(kept[1], whole[2]);
        assert_eq!(whole[1].route_id, "r\"2");
        assert_eq!(reader.bytes_read(), text.len() as u64);
    }

    proptest::proptest! {
        /// The fast path is exact: bit-for-bit what the standard library parses.
        #[test]
        fn float_parser_matches_std(text in r"-?[0-9]{1,18}(\.[0-9]{1,12})?([eE][+-]?[0-9]{1,3})?") {
            let expected: f64 = text.parse().unwrap();
            proptest::prop_assert_eq!(parse_f64(text.as_bytes()).map(f64::to_bits), Some(expected.to_bits()));
        }

        /// No input panics: text over the format's alphabet, read whole and one byte at a time.
        #[test]
        fn never_panics(text in r#"[{}:,"A-C0-9.eN \\-]{0,60}"#, prefix in 0usize..3) {
            let valid = [r#"{"r":{"A":{"A":0,"B":1}"#, r#"{"r":{"#, "{"][prefix];
            let input = format!("{valid}{text}");
            let _ = read_all(&input);
            let mut reader = TravelTimesReader::new(Trickle(input.as_bytes()), "t");
            reader.buf = vec![0; 1];
            let _ = for_each_travel_times(&mut reader, |id| id.len() % 2 == 0, |_| Ok(()));
        }
    }

    #[test]
    fn real_sample_agrees_with_serde_json_entry_by_entry() {
        let text = std::fs::read(crate::testdata::shared(
            "data/lmrrc/sample/travel_times.json",
        ))
        .unwrap();
        let ours: Vec<RouteTravelTimes> = TravelTimesReader::new(&text[..], "sample")
            .collect::<Result<_>>()
            .unwrap();
        let value: serde_json::Value = serde_json::from_slice(&text).unwrap();
        let theirs = travel_times_from_value(&value).unwrap();
        assert_eq!(ours.len(), 5);
        for (a, b) in ours.iter().zip(&theirs) {
            assert_eq!(a.route_id, b.route_id);
            assert!(a.is_square() && a.missing_off_diagonal().0 == 0);
            let index_in_b: HashMap<&str, usize> = b
                .stops
                .iter()
                .enumerate()
                .map(|(k, s)| (s.as_str(), k))
                .collect();
            for (i, from) in a.stops.iter().enumerate() {
                for (j, to) in a.stops.iter().enumerate() {
                    let expected = b.get(index_in_b[from.as_str()], index_in_b[to.as_str()]);
                    assert_eq!(a.get(i, j).to_bits(), expected.to_bits(), "{from}->{to}");
                }
            }
        }
    }

    #[test]
    fn from_value_matches_the_tokenizer() {
        let text = r#"{"r1":{"A":{"A":0,"B":1.5},"B":{"A":2,"B":0}}}"#;
        let value: serde_json::Value = serde_json::from_str(text).unwrap();
        assert_eq!(
            travel_times_from_value(&value).unwrap(),
            read_all(text).unwrap()
        );
    }
}
