// The process's logger: to the journal with each line's priority when stderr is the journal
// (systemd sets JOURNAL_STREAM for a unit's stderr), so `journalctl -p err` filters rimodo's errors;
// otherwise to stderr with a timestamp and the level.
#pragma once

namespace rimodo::service {

// True if JOURNAL_STREAM names stderr's device and inode (systemd(1): "stderr is the journal").
bool StderrIsTheJournal();

// Installs the default spdlog logger "rimodo" as above. Call once, first thing in main().
void InstallLogger();

}  // namespace rimodo::service
