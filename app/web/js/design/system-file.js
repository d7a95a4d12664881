// "Download system file": the design as a mountopt.system/1 file, the study's system with
// the design variables applied (GET .../designs/{k}/system.json, or
// .../generations/{g}/designs/{i}/system.json). The design's detail says whether there is
// one (`system_file`): a design no system file may hold (a load case without equilibrium)
// gets the reason instead of the link, so that no download is an error page.
export function showSystemFile(link, note, design) {
  const file = design.system_file;
  if (!file) {  // an API without system files
    link.hidden = true;
    note.hidden = true;
    return;
  }
  if (file.errors.length) {
    const why = file.errors.map((line) => line.replace(/^\(top level\): /, "")).join("; ");
    link.hidden = true;
    note.textContent = `No system file: this design cannot be written as a mountopt.system/1 file (${why}).`;
    note.hidden = false;
    return;
  }
  link.href = file.path;
  link.setAttribute("download", file.filename);  // token.js names the blob with it
  link.hidden = false;
  note.hidden = true;
}
