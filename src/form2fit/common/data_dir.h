#pragma once
/// Where form2fit finds the data it ships (the kit library, the trained models), so that a build
/// tree, an installed tree and a Debian package all work without the source tree.

#include <filesystem>
#include <string>

namespace form2fit {

/// The data folder, the first of:
/// 1. the environment variable FORM2FIT_DATA;
/// 2. share/form2fit beside the running program's folder: PREFIX/bin/../share/form2fit when
///    installed, BUILD/share/form2fit in a build tree (CMake links its entries to the source's
///    kits/ and models/);
/// 3. the data folder of the install prefix the libraries were configured with (a program of
///    another project linked against an installed form2fit).
/// @throws InputError naming FORM2FIT_DATA when none of them exists, or when FORM2FIT_DATA is set
/// to a folder that does not exist.
std::filesystem::path DataDir();

/// The running program's own path (/proc/self/exe); empty where it cannot be read.
std::filesystem::path ProgramPath();

}  // namespace form2fit
