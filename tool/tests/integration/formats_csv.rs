//! Recording CSV (spec section 1): every input error names file, line and column; a written
//! recording reads back equal.

use rotormix_tool::recording::csv::{self, parse, MIN_DURATION, MIN_MEDIAN_RATE, MIN_ROWS};
use rotormix_tool::recording::Recording;

const HEADER: &str = "t,u1,u2,u3,u4,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,q_w,q_x,q_y,q_z,mode,pos_z,vbat";

/// A valid recording as lines: a comment (line 1), the header (line 2), then `rows` rows at
/// `rate` Hz (row i on line i + 3).
fn lines(rows: usize, rate: f64) -> Vec<String> {
    let mut l = vec!["# synthetic hover".to_string(), HEADER.to_string()];
    for i in 0..rows {
        let t = i as f64 / rate;
        let (c, s) = ((0.1 * t).cos(), (0.1 * t).sin());
        let u = 0.5 + 0.1 * (3.0 * t).sin();
        l.push(format!("{t},{u},{u},{u},{u},0.01,-0.02,0.0,0.1,0.0,9.81,{c},0,0,{s},hover,1.5,16.{i}"));
    }
    l
}

fn text(l: &[String]) -> String {
    l.join("\n") + "\n"
}

fn read(l: &[String]) -> Result<Recording, String> {
    parse(&text(l), "flight.csv", 4, (0.0, 1.0)).map_err(|e| e.to_string())
}

/// The error after replacing line `line` (1-based) with `new`.
fn error_at(line: usize, new: &str) -> String {
    let mut l = lines(300, 100.0);
    l[line - 1] = new.to_string();
    read(&l).unwrap_err()
}

/// Row `i` (0-based) of the valid recording with cell `col` (0-based) replaced.
fn row_with(i: usize, col: usize, cell: &str) -> String {
    let l = lines(i + 1, 100.0);
    let mut cells: Vec<&str> = l[i + 2].split(',').collect();
    cells[col] = cell;
    cells.join(",")
}

#[test]
fn a_valid_recording_parses_with_optional_and_ignored_columns() {
    let mut l = lines(300, 100.0);
    l.insert(150, "# gap: a comment between rows".into());
    l.insert(0, "# a comment before everything".into());
    let r = read(&l).unwrap();
    assert_eq!(r.len(), 300);
    assert_eq!(r.u.len(), 4);
    assert_eq!(r.ignored_columns, ["mode"]);
    let pos = r.pos.as_ref().unwrap();
    assert!(pos[0][0].is_nan() && pos[1][0].is_nan() && pos[2][0] == 1.5);
    assert!(r.vel.is_none() && r.w.is_none());
    assert_eq!(r.vbat.as_ref().unwrap()[1], 16.1);
}

#[test]
fn columns_may_come_in_any_order_and_optional_cells_may_be_missing() {
    let reorder = |line: &str| {
        let mut c: Vec<&str> = line.split(',').collect();
        if c.len() > 10 {
            c.swap(0, 10);
        }
        c.join(",")
    };
    let mut l = lines(300, 100.0);
    l[5] = row_with(3, 16, "");
    l[6] = row_with(4, 17, "nan");
    let l: Vec<String> = l.iter().map(|s| reorder(s)).collect();
    let r = read(&l).unwrap();
    assert_eq!(r.t[1], 0.01);
    assert!(r.pos.as_ref().unwrap()[2][3].is_nan());
    assert!(r.vbat.as_ref().unwrap()[4].is_nan());
}

#[test]
fn header_errors() {
    let e = error_at(2, &HEADER.replace("acc_z,", ""));
    assert_eq!(e, "flight.csv:2 (column acc_z): missing required column `acc_z`");
    let e = error_at(2, &HEADER.replace("mode", "gyro_x"));
    assert_eq!(e, "flight.csv:2:16 (column gyro_x): duplicate column `gyro_x`");
    let e = error_at(2, &HEADER.replace("mode", "u5"));
    assert_eq!(e, "flight.csv:2:16 (column u5): column `u5` names rotor 5, but the model has 4 rotors");
    let e = parse("# only a comment\n\n", "empty.csv", 4, (0.0, 1.0)).unwrap_err().to_string();
    assert_eq!(e, "empty.csv: no header row (the file is empty or only comments)");
}

#[test]
fn cell_errors_name_line_and_column() {
    assert_eq!(error_at(40, &row_with(37, 10, "abc")), "flight.csv:40:11 (column acc_z): not a number: \"abc\"");
    assert_eq!(
        error_at(41, &row_with(38, 6, "")),
        "flight.csv:41:7 (column gyro_y): empty cell in a required column: \"\""
    );
    assert_eq!(
        error_at(42, &row_with(39, 12, "nan")),
        "flight.csv:42:13 (column q_x): not a finite number in a required column: \"nan\""
    );
    assert!(error_at(43, &row_with(40, 1, "inf")).starts_with("flight.csv:43:2 (column u1): not a finite number"));
    assert_eq!(error_at(44, &row_with(41, 17, "x")), "flight.csv:44:18 (column vbat): not a number: \"x\"");
}

#[test]
fn row_length_errors() {
    let row = row_with(10, 0, "0.1");
    let short = row.rsplit_once(',').unwrap().0;
    assert_eq!(error_at(13, short), "flight.csv:13:18 (column vbat): expected 18 cells, found 17");
    assert_eq!(error_at(13, &format!("{row},7")), "flight.csv:13:19: expected 18 cells, found 19");
}

#[test]
fn time_must_increase() {
    let e = error_at(13, &row_with(10, 0, "0.09"));
    assert_eq!(e, "flight.csv:13:1 (column t): time 0.09 s does not increase (previous row: 0.09 s)");
}

#[test]
fn commands_must_lie_in_the_model_range() {
    let e = error_at(20, &row_with(17, 3, "1.2"));
    assert_eq!(e, "flight.csv:20:4 (column u3): command 1.2 outside the model's range [0, 1]");
    // Within the rounding tolerance: accepted and clamped.
    let mut l = lines(300, 100.0);
    l[20] = row_with(18, 3, "1.0000000001");
    assert_eq!(read(&l).unwrap().u[2][18], 1.0);
}

#[test]
fn quaternions_must_be_unit() {
    let row = row_with(20, 11, "0.9");
    assert!(
        error_at(23, &row).starts_with("flight.csv:23:12 (column q_w): quaternion (q_w, q_x, q_y, q_z) has norm 0.9")
    );
    let mut l = lines(300, 100.0);
    l[22] = row_with(20, 11, "1.001");
    let r = read(&l).unwrap();
    let n: f64 = r.q.iter().map(|c| c[20] * c[20]).sum::<f64>();
    assert!((n - 1.0).abs() < 1e-12);
}

#[test]
fn too_little_data_is_refused() {
    let e = read(&lines(MIN_ROWS - 1, 1000.0)).unwrap_err();
    assert_eq!(e, format!("flight.csv: too few rows to say anything: {} (at least {MIN_ROWS} needed)", MIN_ROWS - 1));
    let e = read(&lines(1000, 1000.0)).unwrap_err();
    assert!(e.starts_with("flight.csv: too short to say anything: 0.999 s"), "{e}");
    const { assert!(MIN_DURATION > 0.999) };
    let e = read(&lines(300, 20.0)).unwrap_err();
    assert!(e.starts_with("flight.csv: too sparse to say anything: median rate 20.0 Hz"), "{e}");
    const { assert!(MIN_MEDIAN_RATE > 20.0) };
}

#[test]
fn invalid_utf8_and_missing_files_are_named() {
    let dir = std::env::temp_dir().join(format!("rotormix-formats-csv-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.csv");
    std::fs::write(&path, b"# ok\nt,u1\n0.0,\xff\n").unwrap();
    let e = csv::read(&path, 4, (0.0, 1.0)).unwrap_err().to_string();
    assert_eq!(e, format!("{}:3:5: not UTF-8 text", path.display()));
    let e = csv::read(&dir.join("absent.csv"), 4, (0.0, 1.0)).unwrap_err().to_string();
    assert!(e.contains("absent.csv: cannot read:"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn written_recordings_read_back_equal() {
    let mut l = lines(400, 100.0);
    l[30] = row_with(28, 16, "");
    let mut r = read(&l).unwrap();
    r.vel = Some([vec![0.25; 400], vec![-1e-7; 400], vec![3.0e2; 400]]);
    r.w = Some(vec![vec![1500.5; 400], vec![f64::NAN; 400], vec![1e3; 400], vec![0.0; 400]]);
    let dir = std::env::temp_dir().join(format!("rotormix-formats-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out.csv");
    csv::write_with_comments(&path, &r, &["written by a test"]).unwrap();
    let back = csv::read(&path, 4, (0.0, 1.0)).unwrap();
    let w = back.w.clone().unwrap();
    assert!(w[1].iter().all(|x| x.is_nan()));
    // NaN != NaN: compare the rest exactly, with the NaN column and the ignored columns set aside.
    let strip = |mut r: Recording| {
        r.w.as_mut().unwrap()[1] = Vec::new();
        r.pos.as_mut().unwrap()[0] = Vec::new();
        r.pos.as_mut().unwrap()[1] = Vec::new();
        r.pos.as_mut().unwrap()[2][28] = 0.0;
        r.ignored_columns.clear();
        r
    };
    assert_eq!(strip(back), strip(r));
    assert!(std::fs::read_to_string(&path).unwrap().starts_with("# written by a test\nt,u1,"));
    std::fs::remove_dir_all(&dir).unwrap();
}
