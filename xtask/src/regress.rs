pub fn run() -> Result<(), String> {
    Err("no cases yet".into())
}
