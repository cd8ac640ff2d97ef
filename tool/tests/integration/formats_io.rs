//! Atomic writes and the refusal to write over an input.

use rotormix_tool::io::{check_not_input, write_atomic};

#[test]
fn atomic_writes_replace_the_target_and_leave_no_temporary_files() {
    let dir = std::env::temp_dir().join(format!("rotormix-formats-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out.txt");
    write_atomic(&path, b"first").unwrap();
    write_atomic(&path, b"second").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"second");
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["out.txt"]);
    // A failed write (no such directory) names the file and creates nothing.
    let e = write_atomic(&dir.join("absent/out.txt"), b"x").unwrap_err().to_string();
    assert!(e.contains("absent/out.txt: cannot write (create)"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_output_that_names_an_input_is_refused() {
    let dir = std::env::temp_dir().join(format!("rotormix-formats-io-in-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let input = dir.join("model.toml");
    std::fs::write(&input, "x").unwrap();
    let same = dir.join("sub/../model.toml");
    let e = check_not_input(&same, &[&dir.join("flight.csv"), &input]).unwrap_err().to_string();
    assert!(e.contains("refusing to write over the input"), "{e}");
    assert!(check_not_input(&dir.join("fixed.toml"), &[&input]).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}
