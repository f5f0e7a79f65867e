#!/usr/bin/env python3
"""Static-memory audit of the firmware images of a Cortex-M build (cortex-m4f, cortex-m7).

For one image (the ELF, its .map and the .su/.ci files beside its objects) it reports
  * flash and RAM (.data + .bss), in total and by module: every input section of the
    map is given to a module by its object file (port objects, libc/libm/libgcc/
    libstdc++ archive members) and, for the image's own objects (where the header-only
    library is instantiated), by the function's source file in the .ci call graph
    (lib/, hal/, sim_host/ = the plant, Eigen, libstdc++ headers, the image itself), or
    for data by the symbol's namespace;
  * the worst-case stack of named paths (Servo<...>::tick, the learning update, the
    whole image from the reset handler): GCC's frame sizes (-fstack-usage, in the .ci
    nodes of -fcallgraph-info=su) summed along the deepest path of the call graph; the
    graph is the .ci edges plus the calls found in the disassembly (hand-written asm,
    libgcc/libc members, which have no .ci and whose frames are read from their
    prologues). "unbounded" with the reason for recursion, a call through a pointer
    or a dynamic frame;
  * every heap symbol (malloc & co., operator new/delete, _sbrk, _r variants, and their
    __wrap_/__real_ forms) defined or referenced in the image (nm);
  * the RAM slope per learning sample between two links that differ only in the sample
    capacity (port/audit/probe/: the pil image when the project has it, and a probe);
  * the RAM a contour learned at run time costs (runtime_contour: the pil_load image's
    slope: its task reference in codes, S in 16-bit codes and the log; it keeps no q_d),
    for a contour of a constant orientation and, with the slope of a third link that
    holds the codes of more turning samples, for one whose orientation varies; and the
    longest such contours that fit beside its fixed RAM and stack (max_runtime_samples,
    max_runtime_samples_turning).
  * the longest contour the pil image can learn (learned_contour: its RAM a sample, S
    and the log, beside its fixed RAM and stack; its contour is in flash),
and checks it against the part: the FLASH and RAM regions of the images' linker script,
read from the map's memory configuration (STM32F405 class: 1 MB flash, 128 KB SRAM;
the Cortex-M7 build's STM32H743 class: 2 MB flash, 512 KB AXI SRAM).

  audit.py --build build/cortex-m4f --source . --out out/audit [--probe-build DIR]
           [--image NAME] [--all-images] [--check]
  audit.py --heap-scan FILE...      heap symbols of ELF/object files; exit 1 if any
  audit.py --check-json FILE        re-run the checks on an audit.json; exit 1 on failure

Only the Python standard library and the arm-none-eabi binutils are used.
"""

import argparse
import json
import os
import re
import subprocess
import sys

# The part's regions; set_part() reads them from an image's map (these are the
# STM32F405's, until then).
FLASH_ORIGIN, FLASH_SIZE = 0x08000000, 1024 * 1024
RAM_ORIGIN, RAM_SIZE = 0x20000000, 128 * 1024
# Hardware exception frame with the FPU's lazy-stacked context (26 words: S0-S15 and
# FPSCR beside the 8 core words), pushed on the interrupted stack by every exception
# entry on a Cortex-M4F and on a Cortex-M7 (fpv5-d16 stacks the same D0-D7).
EXCEPTION_FRAME_BYTES = 104
# Functions that call through a pointer to a known set of targets: the start-up runs the
# .preinit_array / .init_array entries (port/cortex_m/startup.cpp).
INDIRECT_TARGETS_FROM_ARRAYS = {"contour_startup": (".preinit_array", ".init_array")}
# Entry points of the audited paths: a regular expression on the demangled name of a
# function of the image; the worst of the matches counts.
DEFAULT_ENTRIES = {
    "servo_tick": r"\bcontour::Servo<.*>::tick<",
    "learning_update": r"\bcontour::(TaskIlc|JointIlc)<.*>::update<|\bpil_learning_update<",
}

HEAP_NAMES = {
    "malloc", "free", "calloc", "realloc", "reallocf", "memalign", "aligned_alloc", "posix_memalign",
    "valloc", "pvalloc", "malloc_usable_size", "sbrk", "_sbrk", "_sbrk_r", "_malloc_r", "_free_r",
    "_calloc_r", "_realloc_r", "_reallocf_r", "_memalign_r", "_valloc_r", "_pvalloc_r",
    "_malloc_usable_size_r", "nano_malloc", "nano_free", "nano_calloc", "nano_realloc",
}


class AuditError(Exception):
    pass


def run(cmd, cwd=None):
    try:
        p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    except FileNotFoundError as e:
        raise AuditError(f"cannot run {cmd[0]}: {e}")
    if p.returncode != 0:
        raise AuditError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout[-4000:]}{p.stderr[-4000:]}")
    return p.stdout


class Tools:
    def __init__(self, prefix):
        self.prefix = prefix
        self._demangled = {}

    def tool(self, name):
        return self.prefix + name

    def demangle(self, names):
        todo = [n for n in set(names) if n not in self._demangled]
        if todo:
            out = run_input([self.tool("c++filt")], "\n".join(todo) + "\n").split("\n")
            for n, d in zip(todo, out):
                self._demangled[n] = d
        return {n: self._demangled[n] for n in names}


def run_input(cmd, text):
    p = subprocess.run(cmd, input=text, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise AuditError(f"{' '.join(cmd)} failed: {p.stderr}")
    return p.stdout


# --- nm: symbols and heap symbols ---------------------------------------------------

def nm_symbols(tools, path):
    """[(name, type, address or None, size or None)] of an ELF or object file."""
    out = run([tools.tool("nm"), "-S", path])
    syms = []
    for line in out.splitlines():
        parts = line.split()
        if not parts or line.endswith(":"):
            continue
        if len(parts) == 2:  # undefined: "U name"
            syms.append((parts[1], parts[0], None, None))
        elif len(parts) == 3:
            syms.append((parts[2], parts[1], int(parts[0], 16), None))
        elif len(parts) == 4:
            syms.append((parts[3], parts[2], int(parts[0], 16), int(parts[1], 16)))
    return syms


def is_heap_symbol(name, demangled):
    base = name
    for prefix in ("__wrap_", "__real_"):
        if base.startswith(prefix):
            base = base[len(prefix):]
    if base in HEAP_NAMES:
        return True
    if re.match(r"^_Z(nw|na|dl|da)", base):  # global operator new / new[] / delete / delete[]
        return True
    d = demangled or ""
    return "operator new" in d or "operator delete" in d


def heap_symbols(tools, path):
    syms = nm_symbols(tools, path)
    dem = tools.demangle([s[0] for s in syms])
    found = []
    for name, typ, _, _ in syms:
        if is_heap_symbol(name, dem[name]):
            found.append({"symbol": name, "demangled": dem[name],
                          "kind": "referenced" if typ in ("U", "w", "v") else "defined", "nm_type": typ})
    return sorted(found, key=lambda s: s["symbol"])


# --- the map file -----------------------------------------------------------------------

def parse_map(path):
    """Output sections, input sections (name, address, size, object) and LOADed objects."""
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    try:
        start = next(i for i, l in enumerate(lines) if l.startswith("Linker script and memory map"))
    except StopIteration:
        raise AuditError(f"{path}: no 'Linker script and memory map' part")
    out_sections, in_sections, loads = [], [], []
    current = None
    pending = None  # a name whose address and size are on the next line
    num = r"0x([0-9a-fA-F]+)"
    for line in lines[start + 1:]:
        if line.startswith("OUTPUT("):
            break
        if line.startswith("LOAD "):
            loads.append(line[5:].strip())
            continue
        if pending is not None:
            m = re.match(r"^\s+" + num + r"\s+" + num + r"(?:\s+(.*))?$", line)
            kind, name = pending
            pending = None
            if m:
                addr, size, rest = int(m.group(1), 16), int(m.group(2), 16), (m.group(3) or "").strip()
                if kind == "out":
                    current = {"name": name, "address": addr, "size": size}
                    out_sections.append(current)
                else:
                    in_sections.append({"out": current["name"] if current else None, "name": name,
                                        "address": addr, "size": size, "object": rest})
                continue
        m = re.match(r"^(\.\S+|COMMON)\s*$", line)
        if m:
            pending = ("out", m.group(1))
            continue
        m = re.match(r"^(\.\S+)\s+" + num + r"\s+" + num + r"(\s|$)", line)
        if m:
            current = {"name": m.group(1), "address": int(m.group(2), 16), "size": int(m.group(3), 16)}
            out_sections.append(current)
            continue
        m = re.match(r"^ (\*fill\*|\S+)\s+" + num + r"\s+" + num + r"(?:\s+(.*))?$", line)
        if m and not m.group(1).startswith("*("):
            in_sections.append({"out": current["name"] if current else None, "name": m.group(1),
                                "address": int(m.group(2), 16), "size": int(m.group(3), 16),
                                "object": (m.group(4) or "").strip()})
            continue
        m = re.match(r"^ (\.\S+|COMMON)\s*$", line)
        if m:
            pending = ("in", m.group(1))
            continue
    # A merged string section (.rodata.str1.4) may be listed with the size of the
    # section it was merged into, at the address of the next one: clip every input
    # section to the start of the next, so that nothing is counted twice.
    by_out = {}
    for sec in in_sections:
        by_out.setdefault(sec["out"], []).append(sec)
    for secs in by_out.values():
        secs.sort(key=lambda x: x["address"])
        for a, b in zip(secs, secs[1:]):
            if b["address"] >= a["address"] and a["address"] + a["size"] > b["address"]:
                a["size"] = b["address"] - a["address"]
    return out_sections, in_sections, loads


def set_part(map_path):
    """The FLASH and RAM regions of the map's memory configuration become the part's."""
    global FLASH_ORIGIN, FLASH_SIZE, RAM_ORIGIN, RAM_SIZE
    with open(map_path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    regions = dict((m.group(1), (int(m.group(2), 16), int(m.group(3), 16)))
                   for m in re.finditer(r"^(FLASH|RAM)\s+0x([0-9a-fA-F]+)\s+0x([0-9a-fA-F]+)", text, re.M))
    if "FLASH" not in regions or "RAM" not in regions:
        raise AuditError(f"{map_path}: no FLASH and RAM regions in its memory configuration")
    (FLASH_ORIGIN, FLASH_SIZE), (RAM_ORIGIN, RAM_SIZE) = regions["FLASH"], regions["RAM"]


def region_of(address):
    if FLASH_ORIGIN <= address < FLASH_ORIGIN + FLASH_SIZE:
        return "flash"
    if RAM_ORIGIN <= address < RAM_ORIGIN + RAM_SIZE:
        return "ram"
    return None


# --- modules ----------------------------------------------------------------------------

def archive_module(obj):
    m = re.search(r"([^/]+)\.a\(", obj)
    lib = m.group(1) if m else obj
    if lib.startswith("libgcc"):
        return "libgcc"
    if lib.startswith("libstdc++") or lib.startswith("libsupc++"):
        return "libstdc++"
    if lib.startswith("libm"):
        return "libm"
    if lib.startswith("libc") or lib.startswith("libg") or lib.startswith("libnosys"):
        return "libc"
    return lib


def module_of_source(path, source_root):
    """Module of a function from the source file of its definition (.ci label)."""
    p = os.path.normpath(path)
    root = os.path.normpath(source_root) + os.sep
    if "eigen3" in p or "/Eigen/" in p:
        return "eigen"
    if p.startswith("/usr/") or "<built-in>" in p:
        return "libstdc++"
    rel = p[len(root):] if p.startswith(root) else p
    if rel.startswith("lib/"):
        return "lib"
    if rel.startswith("hal/"):
        return "hal"
    if rel.startswith("sim_host/") or "plant" in os.path.basename(rel):
        return "plant"
    if rel.startswith(("port/cortex_m/", "port/stm32f405/", "port/mps2_an500/")):
        return "port"
    return "image"


def mangled_scope(name):
    """Namespace components of a mangled name (_ZN7contour6racer3... -> contour::racer3)."""
    n = re.sub(r"\.(isra|constprop|part|cold|lto_priv|str\d*)\.?\d*.*$", "", name)
    m = re.match(r"^_Z+N?[KVr]*", n)
    if not m:
        return []
    i, comps = m.end(), []
    while i < len(n):
        if n[i] == "L":
            i += 1
            continue
        m = re.match(r"\d+", n[i:])
        if not m:
            break
        length = int(m.group(0))
        i += len(m.group(0))
        comps.append(n[i:i + length])
        i += length
    return comps


def section_symbol(section_name):
    """The symbol a -ffunction-sections / -fdata-sections input section is named after."""
    s = section_name
    for prefix in (".text.startup.", ".text.unlikely.", ".text.hot.", ".text.", ".rodata.", ".data.rel.ro.",
                   ".data.", ".bss.", ".tbss.", ".tdata."):
        if s.startswith(prefix):
            s = s[len(prefix):]
            break
    else:
        return None
    return re.sub(r"\.str\d+\.\d+$|\.cst\d+$", "", s)


class ModuleMap:
    """Module of an input section: by object, then by function source, then by scope."""

    def __init__(self, source_root, function_sources):
        self.source_root = source_root
        self.function_module = {f: module_of_source(src, source_root) for f, src in function_sources.items()}
        # contour::<X> scopes (namespaces, classes) that hold library functions.
        self.lib_scopes = {}
        for f, mod in self.function_module.items():
            comps = mangled_scope(f)
            if len(comps) >= 3 and comps[0] == "contour" and mod in ("lib", "hal", "plant", "port"):
                self.lib_scopes.setdefault(comps[1], mod)

    def of_symbol(self, sym):
        if sym is None:
            return "image"
        base = re.sub(r"\.(isra|constprop|part|cold)\.\d+$", "", sym)
        for s in (sym, base):
            if s in self.function_module:
                return self.function_module[s]
        comps = mangled_scope(sym)
        if not comps:
            if sym.startswith(("_ZSt", "_ZNSt", "_ZNKSt", "_ZGVZNSt")):
                return "libstdc++"
            return "image"
        top = comps[0]
        if top == "contour":
            if len(comps) <= 2:
                return "lib"  # contour::<name>
            fixed = {"sim": "plant", "hal": "hal", "port": "port"}
            if comps[1] in fixed:
                return fixed[comps[1]]
            # contour::<X>::...: the library's when X holds library functions
            # (contour::detail, contour::racer3, a class template); else the image's
            # (contour::fk_check).
            return self.lib_scopes.get(comps[1], "image")
        if top == "Eigen":
            return "eigen"
        if top in ("St", "std", "__gnu_cxx", "__cxxabiv1"):
            return "libstdc++"
        return "image"

    def of_section(self, sec):
        obj = sec["object"]
        if sec["name"] == "*fill*":
            return "padding"
        if obj == "linker stubs" or not obj:
            return "linker"
        if ".a(" in obj:
            return archive_module(obj)
        if "contour_port.dir" in obj:
            return "port"
        if "plant" in os.path.basename(obj):
            return "plant"
        return self.of_symbol(section_symbol(sec["name"]))


# --- call graph and stack ---------------------------------------------------------------

def parse_ci(path):
    """(nodes, edges) of a -fcallgraph-info=su file: nodes[name] = (frame, qualifiers,
    source), edges = [(caller, callee, location)]. Names are the assembler names."""
    nodes, edges = {}, []
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = re.match(r'^node: \{ title: "([^"]*)" label: "((?:[^"\\]|\\.)*)"(.*)\}', line)
            if m:
                title = m.group(1).rsplit(":", 1)[-1]
                label = m.group(2).split("\\n")
                sm = re.search(r"(\d+) bytes \(([a-z, ]+)\)", m.group(2))
                if sm:
                    src = label[1].rsplit(":", 2)[0] if len(label) > 1 else ""
                    nodes[title] = (int(sm.group(1)), sm.group(2), src)
                continue
            m = re.match(r'^edge: \{ sourcename: "([^"]*)" targetname: "([^"]*)"(?: label: "([^"]*)")?', line)
            if m:
                edges.append((m.group(1).rsplit(":", 1)[-1], m.group(2).rsplit(":", 1)[-1], m.group(3) or ""))
    return nodes, edges


def disassemble(tools, elf):
    """{function: {"frame": bytes, "dynamic": bool, "calls": set, "indirect": [insn]}} read
    from the machine code (objdump -d): pushes, vpushes and sp decrements of its body."""
    out = run([tools.tool("objdump"), "-d", "--no-show-raw-insn", elf])
    funcs, cur = {}, None
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if m:
            cur = funcs.setdefault(m.group(1), {"frame": 0, "dynamic": False, "calls": set(), "indirect": []})
            continue
        if cur is None:
            continue
        m = re.match(r"^\s+[0-9a-f]+:\s+(\S+)\s*(.*)$", line)
        if not m:
            continue
        op, args = m.group(1), m.group(2).split(";")[0].split("@")[0].strip()
        if op in ("push", "push.w") or (op in ("stmdb", "stmdb.w", "stmfd") and args.startswith("sp!")):
            cur["frame"] += 4 * count_registers(args)
        elif op in ("vpush", "vpush.64", "vpush.32", "vstmdb") and ("sp!" in args or op.startswith("vpush")):
            regs = count_registers(args)
            cur["frame"] += (8 if "d" in args.split("{")[-1] else 4) * regs
        elif re.match(r"^(sub|subw|sub\.w|subs)$", op) and re.match(r"^sp,\s*(sp,\s*)?", args):
            rest = re.sub(r"^sp,\s*(sp,\s*)?", "", args)
            im = re.match(r"^#(\d+)", rest)
            if im:
                cur["frame"] += int(im.group(1))
            else:
                cur["dynamic"] = True
        elif op in ("str", "str.w") and re.search(r"\[sp,\s*#-(\d+)\]!", args):
            cur["frame"] += int(re.search(r"\[sp,\s*#-(\d+)\]!", args).group(1))
        elif re.match(r"^(bl|blx|b|b\.n|b\.w|bx)$", op) or re.match(r"^b(eq|ne|cs|cc|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)(\.n|\.w)?$", op):
            t = re.search(r"<([^>+]+)(\+0x[0-9a-f]+)?>", args)
            if t:
                cur["calls"].add(t.group(1))
            elif op in ("blx", "bx") and re.match(r"^r\d+|^ip$|^sl$|^fp$", args) and args != "lr":
                cur["indirect"].append(f"{op} {args}")
    for name, f in funcs.items():
        f["calls"].discard(name)  # branches inside the function
    return funcs


def count_registers(args):
    m = re.search(r"\{([^}]*)\}", args)
    if not m:
        return 0
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.match(r"^([rsd])(\d+)-[rsd]?(\d+)$", part)
        n += int(r.group(3)) - int(r.group(2)) + 1 if r else (1 if part else 0)
    return n


def array_targets(tools, elf, section, addr_to_func):
    """Function symbols held in a pointer array section (.init_array)."""
    try:
        out = run([tools.tool("objdump"), "-s", "-j", section, elf])
    except AuditError:
        return []
    targets = []
    for line in out.splitlines():
        m = re.match(r"^ ([0-9a-f]{8}) ((?:[0-9a-f]{8} ?){1,4})", line)
        if not m:
            continue
        for word in m.group(2).split():
            value = int.from_bytes(bytes.fromhex(word), "little") & ~1
            if value in addr_to_func:
                targets.append(addr_to_func[value])
    return targets


class StackGraph:
    def __init__(self, tools, elf, ci_files):
        self.frames, self.qualifiers, self.sources = {}, {}, {}
        self.edges, self.indirect = {}, {}
        for ci in ci_files:
            nodes, edges = parse_ci(ci)
            for n, (frame, qual, src) in nodes.items():
                self.frames[n] = frame
                self.qualifiers[n] = qual
                self.sources[n] = src
            for a, b, loc in edges:
                if b == "__indirect_call":
                    self.indirect.setdefault(a, []).append(f"call through a pointer at {loc or '?'}")
                else:
                    self.edges.setdefault(a, set()).add(b)
        self.binary = disassemble(tools, elf)
        syms = nm_symbols(tools, elf)
        self.functions = {s[0] for s in syms if s[1] in "TtWw" and s[2] is not None}
        addr_to_func = {}
        for name, typ, addr, _ in syms:
            if typ in "TtWw" and addr is not None:
                addr_to_func.setdefault(addr & ~1, name)
        self.resolved = {}
        for func, sections in INDIRECT_TARGETS_FROM_ARRAYS.items():
            targets = []
            for sec in sections:
                targets += array_targets(tools, elf, sec, addr_to_func)
            self.resolved[func] = targets
        self.memo = {}

    def callees(self, f):
        calls = set(self.edges.get(f, set())) | set(self.binary.get(f, {}).get("calls", set()))
        calls |= set(self.resolved.get(f, []))
        # A .ci edge may name a function the linker discarded or never needed (inlined
        # builtins); only callees that are in the image count.
        return sorted(c for c in calls if c in self.binary or c in self.functions)

    def frame(self, f):
        """(bytes, None) or (None, reason)."""
        if f in self.frames:
            q = self.qualifiers[f]
            if "dynamic" in q and "bounded" not in q:
                return None, f"dynamic frame (alloca or a variable-length array) in {f}"
            return self.frames[f], None
        b = self.binary.get(f)
        if b is None:
            return 0, None
        if b["dynamic"]:
            return None, f"stack pointer moved by a register in {f} (dynamic frame)"
        return b["frame"], None

    def indirect_reasons(self, f):
        if f in self.resolved:
            return []
        reasons = list(self.indirect.get(f, []))
        if f not in self.frames:
            reasons += [f"call through a pointer ({i}) in {f}" for i in self.binary.get(f, {}).get("indirect", [])]
        return reasons

    def worst(self, f, stack=()):
        """(bytes, [path]) or (None, reason, [path])."""
        if f in stack:
            cycle = list(stack[stack.index(f):]) + [f]
            return None, "recursion: " + " -> ".join(cycle), list(stack) + [f]
        if f in self.memo:
            return self.memo[f]
        frame, reason = self.frame(f)
        if reason:
            return None, reason, [f]
        ind = self.indirect_reasons(f)
        if ind:
            return None, ind[0], [f]
        best = (0, [])
        for c in self.callees(f):
            r = self.worst(c, stack + (f,))
            if r[0] is None:
                res = (None, r[1], [f] + r[2])
                self.memo[f] = res
                return res
            if r[0] > best[0] or not best[1]:
                best = (r[0], r[1])
        res = (frame + best[0], [f] + best[1])
        self.memo[f] = res
        return res


def entry_stack(graph, tools, pattern):
    funcs = sorted(graph.functions)
    dem = tools.demangle(funcs)
    matches = [f for f in funcs if re.search(pattern, dem[f])]
    if not matches:
        return {"value": None, "reason": f"no function of the image matches /{pattern}/ (inlined into its caller, "
                                         "or not in this image)"}
    results = []
    for f in matches:
        r = graph.worst(f)
        results.append((f, r))
    unbounded = [(f, r) for f, r in results if r[0] is None]
    if unbounded:
        f, r = unbounded[0]
        return {"value": "unbounded", "function": f, "demangled": dem[f], "reason": r[1],
                "path": describe_path(graph, tools, r[2]), "candidates": [m for m in matches]}
    f, r = max(results, key=lambda x: x[1][0])
    return {"value": r[0], "function": f, "demangled": dem[f], "path": describe_path(graph, tools, r[1]),
            "candidates": matches}


def describe_path(graph, tools, path):
    dem = tools.demangle(path)
    out = []
    for f in path:
        frame, _ = graph.frame(f)
        out.append({"function": f, "demangled": dem[f], "frame_bytes": frame,
                    "from": ".ci" if f in graph.frames else "disassembly"})
    return out


# --- one image ----------------------------------------------------------------------------

def find_link_dirs(build_root, image):
    dirs = []
    for d, subdirs, _ in os.walk(build_root):
        if os.path.basename(d) == "CMakeFiles" and image + ".dir" in subdirs:
            dirs.append(os.path.dirname(d))
        # Do not descend into other build trees nested in this one.
        subdirs[:] = [s for s in subdirs if not os.path.exists(os.path.join(d, s, "CMakeCache.txt"))]
    return dirs


def ci_files_of(build_root, image, loads):
    link_dirs = find_link_dirs(build_root, image)
    files, missing = [], []
    for obj in loads:
        if obj.endswith(".a") or ".a(" in obj:
            continue
        cands = [obj] if os.path.isabs(obj) else [os.path.join(d, obj) for d in link_dirs]
        found = False
        for c in cands:
            if os.path.exists(c):
                ci = re.sub(r"\.(obj|o)$", "", c) + ".ci"
                if os.path.exists(ci):
                    files.append(os.path.normpath(ci))
                else:
                    missing.append(os.path.normpath(ci))
                found = True
                break
        if not found:
            missing.append(obj)
    return files, missing


def audit_image(tools, elf, build_root, source_root, entries):
    image = os.path.splitext(os.path.basename(elf))[0]
    map_path = os.path.splitext(elf)[0] + ".map"
    if not os.path.exists(map_path):
        raise AuditError(f"{map_path}: no map file beside the image")
    out_sections, in_sections, loads = parse_map(map_path)
    ci_files, ci_missing = ci_files_of(build_root, image, loads)
    graph = StackGraph(tools, elf, ci_files)
    modules = ModuleMap(source_root, graph.sources)

    # Totals from the output sections; the stack is reserved RAM, not .data/.bss.
    flash, data, bss, stack_reserved = 0, 0, 0, 0
    for s in out_sections:
        if s["size"] == 0:
            continue
        reg = region_of(s["address"])
        if s["name"] == ".stack":
            stack_reserved = s["size"]
        elif s["name"] == ".data":
            data += s["size"]
            flash += s["size"]  # its load image
        elif reg == "ram":
            bss += s["size"]
        elif reg == "flash":
            flash += s["size"]
    flash_by, ram_by = {}, {}
    symbols_ram = []
    for sec in in_sections:
        if sec["size"] == 0 or sec["out"] in (None, ".stack"):
            continue
        reg = region_of(sec["address"])
        mod = modules.of_section(sec)
        if sec["out"] == ".data":
            flash_by[mod] = flash_by.get(mod, 0) + sec["size"]
            ram_by[mod] = ram_by.get(mod, 0) + sec["size"]
        elif reg == "flash":
            flash_by[mod] = flash_by.get(mod, 0) + sec["size"]
        elif reg == "ram":
            ram_by[mod] = ram_by.get(mod, 0) + sec["size"]
        if reg == "ram" and sec["name"] != "*fill*":
            symbols_ram.append((section_symbol(sec["name"]) or sec["name"], sec["size"], mod))
    # Alignment between output sections, which no input section covers.
    for by, total in ((flash_by, flash), (ram_by, data + bss)):
        gap = total - sum(by.values())
        if gap:
            by["padding"] = by.get("padding", 0) + gap

    heap = heap_symbols(tools, elf)

    stacks = {}
    for key, pattern in entries.items():
        stacks[key] = entry_stack(graph, tools, pattern)
    main = graph.worst("contour_reset_handler") if "contour_reset_handler" in graph.functions else \
        graph.worst("main")
    if main[0] is None:
        stacks["main"] = {"value": "unbounded", "reason": main[1], "path": describe_path(graph, tools, main[2])}
    else:
        stacks["main"] = {"value": main[0], "function": main[1][0], "path": describe_path(graph, tools, main[1])}
    # Exception handlers of the vector table other than reset: each adds the hardware
    # frame; the fault handler runs on its own stack (port/cortex_m/fault.cpp).
    handlers = vector_handlers(tools, elf)
    worst_handler, worst_handler_name = 0, None
    for h in handlers:
        if h == "contour_reset_handler":
            continue
        extra = EXCEPTION_FRAME_BYTES
        if h != "contour_fault_entry":
            r = graph.worst(h)
            if r[0] is None:
                worst_handler, worst_handler_name = None, f"{h}: {r[1]}"
                break
            extra += r[0]
        if extra > worst_handler:
            worst_handler, worst_handler_name = extra, h
    if stacks["main"]["value"] == "unbounded" or worst_handler is None:
        stacks["worst"] = {"value": "unbounded",
                           "reason": stacks["main"].get("reason") or worst_handler_name}
    else:
        stacks["worst"] = {"value": stacks["main"]["value"] + worst_handler,
                           "reason": f"reset handler path + one exception ({worst_handler_name}, "
                                     f"{worst_handler} B incl. the {EXCEPTION_FRAME_BYTES} B FPU frame)"}

    dem = tools.demangle([s[0] for s in symbols_ram])
    top = sorted(symbols_ram, key=lambda s: -s[1])[:12]
    return {
        "image": image,
        "elf": os.path.abspath(elf),
        "map": os.path.abspath(map_path),
        "flash_bytes": flash,
        "ram_bytes": data + bss,
        "data_bytes": data,
        "bss_bytes": bss,
        "stack_reserved_bytes": stack_reserved,
        "flash_bytes_by_module": dict(sorted(flash_by.items(), key=lambda kv: -kv[1])),
        "ram_bytes_by_module": dict(sorted(ram_by.items(), key=lambda kv: -kv[1])),
        "ram_largest_symbols": [{"symbol": s, "demangled": dem[s], "bytes": n, "module": m} for s, n, m in top],
        "stack_bytes_servo_tick": stacks["servo_tick"]["value"],
        "stack_bytes_learning_update": stacks["learning_update"]["value"],
        "stack_bytes_main": stacks["main"]["value"],
        "stack_bytes_worst": stacks["worst"]["value"],
        "stack_paths": stacks,
        "heap_symbols": heap,
        "call_graph_files": ci_files,
        "call_graph_files_missing": ci_missing,
    }


def vector_handlers(tools, elf):
    syms = nm_symbols(tools, elf)
    addr_to_func = {}
    for name, typ, addr, _ in syms:
        if typ in "TtWw" and addr is not None:
            addr_to_func.setdefault(addr & ~1, name)
    return sorted(set(array_targets(tools, elf, ".isr_vector", addr_to_func)))


# --- the RAM slope ------------------------------------------------------------------------

def build_probes(args, source_root, toolchain, main_build):
    """Configure the probe build. The pil_load copies take the main build's capacity and
    turning samples, so that its shipped image is one of them and the slopes hold at its
    configuration."""
    probe_src = os.path.join(source_root, "port", "audit", "probe")
    build = os.path.abspath(args.probe_build)
    cfg = ["cmake", "-S", probe_src, "-B", build, "-G", "Unix Makefiles",
           "--toolchain", toolchain,
           "-DCMAKE_BUILD_TYPE=Release", f"-DCONTOUR_SOURCE_DIR={source_root}",
           "-DCONTOUR_WARNINGS_AS_ERRORS=ON", "-DCONTOUR_ASSERTIONS=OFF",
           f"-DCONTOUR_AUDIT_CAPACITIES={args.capacities}",
           f"-DCONTOUR_AUDIT_HEAP_PROBE={os.path.abspath(args.heap_probe) if args.heap_probe else ''}"]
    for key in ("CONTOUR_PIL_LOAD_CAPACITY", "CONTOUR_PIL_LOAD_TURNING"):
        value = cache_value(main_build, key)
        if value is not None:
            cfg.append(f"-D{key}={value}")
    run(cfg)
    manifest = []
    with open(os.path.join(build, "audit_probes.txt")) as f:
        for line in f:
            parts = line.split()
            if parts:
                manifest.append(parts)
    return build, manifest


def link(build, targets, jobs):
    p = subprocess.run(["cmake", "--build", build, "-j", str(jobs), "--target"] + targets,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return p.returncode == 0, p.stdout


def slope_of(tools, build, kind, ns, targets, jobs, log, shipped=None):
    """The RAM slope between the links of `targets` (in the probe build) at capacities
    ns. shipped = (index, path without extension): that one is the image of the main
    build, linked already with the same toolchain and flags, so only the other is built."""
    paths = [os.path.join(build, "firmware", t) for t in targets]
    to_link = list(targets)
    if shipped:
        paths[shipped[0]] = shipped[1]
        to_link = [t for i, t in enumerate(targets) if i != shipped[0]]
    ok, out = link(build, to_link, jobs)
    if not ok:
        errors = [l for l in out.splitlines() if "error" in l.lower() and not l.startswith("gmake")][:6]
        log.append(f"{kind}: build of {' '.join(to_link)} failed: " + ("\n  ".join(errors) or out[-2000:]))
        return None
    rams, elfs, syms = [], [], []
    for path in paths:
        elf = path + ".elf"
        out_sections, in_sections, _ = parse_map(path + ".map")
        ram = sum(s["size"] for s in out_sections if s["name"] != ".stack" and s["size"] and
                  region_of(s["address"]) == "ram")
        rams.append(ram)
        elfs.append(elf)
        per = {}
        for sec in in_sections:
            if sec["out"] in (".data", ".bss") and sec["size"]:
                name = section_symbol(sec["name"]) or sec["name"]
                per[name] = per.get(name, 0) + sec["size"]
        syms.append(per)
    dn = ns[1] - ns[0]
    growth = {}
    for name in set(syms[0]) | set(syms[1]):
        d = syms[1].get(name, 0) - syms[0].get(name, 0)
        if d:
            growth[name] = d / dn
    dem = tools.demangle(list(growth))
    return {
        "source": kind,
        "capacities": ns,
        "ram_bytes": rams,
        "elf": elfs,
        "ram_bytes_per_sample": (rams[1] - rams[0]) / dn,
        "per_sample_by_symbol": [{"symbol": s, "demangled": dem[s], "bytes_per_sample": b}
                                 for s, b in sorted(growth.items(), key=lambda kv: -kv[1])],
    }


def toolchain_of(build, source_root):
    """The toolchain file of the main build (its cache), for the probe build."""
    cache = os.path.join(build, "CMakeCache.txt")
    try:
        with open(cache) as f:
            m = re.search(r"^CMAKE_TOOLCHAIN_FILE:\w+=(.+)$", f.read(), re.M)
    except OSError:
        m = None
    if not m:
        raise AuditError(f"{cache}: no CMAKE_TOOLCHAIN_FILE: the probe build needs the build's toolchain")
    path = m.group(1).strip()
    return path if os.path.isabs(path) else os.path.join(source_root, path)


def learned_contour(pil, slope_pil, capacity, grid_rate_hz):
    """The pil image, whose contour lies in flash: its RAM a learning sample (S and the
    log, the slope of its two builds), its fixed RAM (the intercept), its reserved stack,
    and the longest contour whose learning state fits beside them, in samples and in
    seconds at its grid. None without the image and its slope."""
    if not (pil and slope_pil):
        return None
    per_sample = slope_pil["ram_bytes_per_sample"]
    fixed = slope_pil["ram_bytes"][0] - per_sample * slope_pil["capacities"][0]
    free = RAM_SIZE - pil["stack_reserved_bytes"] - fixed
    samples = int(free // per_sample) if per_sample > 0 and free > 0 else 0
    rate = grid_rate_hz or 0
    return {
        "image": "pil",
        "image_capacity_samples": capacity,
        "grid_rate_hz": rate,
        "learning_bytes_per_sample": per_sample,
        "fixed_ram_bytes": fixed,
        "stack_reserved_bytes": pil["stack_reserved_bytes"],
        "max_learned_samples": samples,
        "max_learned_seconds": (samples - 1) / rate if samples > 1 and rate > 0 else 0.0,
    }


def cache_value(build, cache_key):
    """The whole number of the main build's cache entry cache_key, or None."""
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            m = re.search(rf"^{cache_key}:\w+=(\d+)$", f.read(), re.M)
    except OSError:
        return None
    return int(m.group(1)) if m else None


def shipped_image(build, name, cache_key, ns):
    """(index in ns, path without extension) of the main build's image `name` when its
    capacity (the cache entry cache_key) is one of ns, else None."""
    path = os.path.join(build, "firmware", name)
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            m = re.search(rf"^{cache_key}:\w+=(\d+)$", f.read(), re.M)
    except OSError:
        return None
    if not m or not os.path.exists(path + ".map") or int(m.group(1)) not in ns:
        return None
    return ns.index(int(m.group(1))), path


def runtime_contour(load, slope_pil, slope_load, slope_turning, capacity, turning):
    """The pil_load image, which learns a contour read at run time and so holds it in RAM:
    its RAM a sample (the slope of its two builds: the task reference, S and the log; the
    contour's own share is the growth of its case source, the rest the learning state's),
    which is a sample's of a constant orientation (the image's codes hold `turning`
    turning samples beyond its capacity, and the slope keeps that number); the RAM a
    sample whose orientation varies takes more (slope_turning: the growth with the
    turning samples the codes hold, at the same capacity); its fixed RAM (the intercept:
    RAM(n) = fixed + n x per sample, with `turning` held), its reserved stack, and the
    longest contours that fit beside them. None without the image and both slopes."""
    if not (load and slope_pil and slope_load):
        return None
    per_sample = slope_load["ram_bytes_per_sample"]
    contour = sum(g["bytes_per_sample"] for g in slope_load["per_sample_by_symbol"]
                  if "case_source" in (g["demangled"] or g["symbol"]))
    learning = per_sample - contour if contour > 0 else slope_pil["ram_bytes_per_sample"]
    turn = slope_turning["ram_bytes_per_sample"] if slope_turning else None
    fixed = slope_load["ram_bytes"][0] - per_sample * slope_load["capacities"][0] - (turn or 0) * (turning or 0)
    free = RAM_SIZE - load["stack_reserved_bytes"] - fixed
    samples = int(free // per_sample) if per_sample > 0 and free > 0 else 0
    turning_samples = int(free // (per_sample + turn)) if turn is not None and free > 0 else None
    return {
        "image": "pil_load",
        "image_capacity_samples": capacity,
        "contour_bytes_per_sample": per_sample - learning,
        "learning_bytes_per_sample": learning,
        "ram_bytes_per_runtime_sample": per_sample,
        "fixed_ram_bytes": fixed,
        "stack_reserved_bytes": load["stack_reserved_bytes"],
        "max_runtime_samples": samples,
        "max_runtime_seconds_at_500_hz": (samples - 1) / 500.0 if samples > 1 else 0.0,
        "image_turning_samples": turning,
        "turning_bytes_per_sample": turn,
        "ram_bytes_per_turning_runtime_sample": per_sample + turn if turn is not None else None,
        "max_runtime_samples_turning": turning_samples,
        "max_runtime_seconds_turning_at_500_hz": (turning_samples - 1) / 500.0 if turning_samples and turning_samples > 1 else 0.0,
    }


# --- checks ---------------------------------------------------------------------------------

def check_image(img):
    """[(name, ok, detail)] for one audited image."""
    checks = []
    heap = img.get("heap_symbols") or []
    checks.append(("no heap symbols", not heap, ", ".join(h["symbol"] for h in heap) or "none"))
    checks.append(("flash fits", img["flash_bytes"] <= FLASH_SIZE, f"{img['flash_bytes']} of {FLASH_SIZE} B"))
    ram = img["ram_bytes"]
    reserved = img.get("stack_reserved_bytes", 0)
    checks.append(("RAM + reserved stack fit", ram + reserved <= RAM_SIZE,
                   f"{ram} + {reserved} of {RAM_SIZE} B"))
    worst = img.get("stack_bytes_worst")
    if not isinstance(worst, int):
        reason = (img.get("stack_paths", {}).get("worst", {}) or {}).get("reason", "")
        checks.append(("worst-case stack bounded", False, f"{worst}: {reason}"))
    else:
        checks.append(("RAM + worst-case stack fit", ram + worst <= RAM_SIZE, f"{ram} + {worst} of {RAM_SIZE} B"))
        checks.append(("worst-case stack within the reserved stack", worst <= reserved,
                       f"{worst} of {reserved} B reserved"))
    for key in ("stack_bytes_servo_tick", "stack_bytes_learning_update"):
        v = img.get(key)
        if v == "unbounded":
            checks.append((key + " bounded", False, img["stack_paths"][key[12:]].get("reason", "")))
    return checks


def evaluate(report):
    results = []
    for name, img in report["images"].items():
        for check, ok, detail in check_image(img):
            results.append({"image": name, "check": check, "ok": ok, "detail": detail})
    return results


# --- output -------------------------------------------------------------------------------------

def fmt_stack(img, key):
    v = img.get("stack_bytes_" + key)
    info = img.get("stack_paths", {}).get(key, {})
    if isinstance(v, int):
        return f"{v} B"
    if v == "unbounded":
        return f"unbounded ({info.get('reason', '')})"
    return f"n/a ({info.get('reason', '')})"


def table(report):
    lines = []
    p = report
    lines.append(f"static-memory audit of {p['elf']}")
    lines.append(f"  part: {FLASH_SIZE // 1024} KB flash at {FLASH_ORIGIN:#010x}, {RAM_SIZE // 1024} KB SRAM at "
                 f"{RAM_ORIGIN:#010x} (the linker script's regions)")
    lines.append(f"  flash {p['flash_bytes']:>8} B   ram (data + bss) {p['ram_bytes']:>7} B "
                 f"(data {p['data_bytes']}, bss {p['bss_bytes']})   stack reserved {p['stack_reserved_bytes']} B")
    mods = sorted(set(p["flash_bytes_by_module"]) | set(p["ram_bytes_by_module"]),
                  key=lambda m: -(p["flash_bytes_by_module"].get(m, 0) + p["ram_bytes_by_module"].get(m, 0)))
    lines.append("")
    lines.append(f"  {'module':<12} {'flash B':>9} {'ram B':>9}")
    for m in mods:
        lines.append(f"  {m:<12} {p['flash_bytes_by_module'].get(m, 0):>9} {p['ram_bytes_by_module'].get(m, 0):>9}")
    lines.append(f"  {'total':<12} {p['flash_bytes']:>9} {p['ram_bytes']:>9}")
    lines.append("")
    lines.append("  largest RAM symbols:")
    for s in p["ram_largest_symbols"][:8]:
        lines.append(f"    {s['bytes']:>8} B  {s['module']:<6} {s['demangled'][:100]}")
    lines.append("")
    lines.append("  worst-case stack (GCC -fstack-usage frames along the deepest call path):")
    for key, label in (("servo_tick", "servo tick"), ("learning_update", "learning update"),
                       ("main", "reset handler + main"), ("worst", "whole image, one exception")):
        lines.append(f"    {label:<28} {fmt_stack(p, key)}")
        info = p["stack_paths"].get(key, {})
        if info.get("demangled"):
            lines.append(f"      entry: {info['demangled'][:150]}")
    lines.append("")
    heap = p["heap_symbols"]
    lines.append(f"  heap symbols: {', '.join(h['symbol'] for h in heap) if heap else 'none'}")
    s = p.get("ram_slope")
    if s:
        lines.append(f"  RAM per learning sample: {s['ram_bytes_per_sample']:.2f} B  ({s['source']}: "
                     f"N = {s['capacities'][0]} -> {s['capacities'][1]}, ram {s['ram_bytes'][0]} -> "
                     f"{s['ram_bytes'][1]} B)")
        for g in s["per_sample_by_symbol"][:6]:
            lines.append(f"    {g['bytes_per_sample']:>7.2f} B  {g['demangled'][:100]}")
    other = p.get("ram_slope_probe")
    if other and other is not s:
        lines.append(f"  probe (SampledReference + TaskIlc + Servo log): {other['ram_bytes_per_sample']:.2f} B a sample")
    rt = p.get("runtime_contour")
    if rt:
        lines.append(f"  a contour learned at run time (pil_load, capacity {rt['image_capacity_samples']}): "
                     f"{rt['ram_bytes_per_runtime_sample']:.2f} B a sample (task reference "
                     f"{rt['contour_bytes_per_sample']:.2f}, S + log {rt['learning_bytes_per_sample']:.2f}); "
                     f"the longest that fits: {rt['max_runtime_samples']} samples "
                     f"({rt['max_runtime_seconds_at_500_hz']:.2f} s at 500 Hz) beside {rt['fixed_ram_bytes']:.0f} B "
                     f"of fixed RAM and {rt['stack_reserved_bytes']} B of stack (a contour of a constant orientation)")
        if rt.get("turning_bytes_per_sample") is not None:
            lines.append(f"  the same, the orientation varying: {rt['ram_bytes_per_turning_runtime_sample']:.2f} B a sample "
                         f"(its rotation codes {rt['turning_bytes_per_sample']:.2f} more); the longest that fits: "
                         f"{rt['max_runtime_samples_turning']} samples "
                         f"({rt['max_runtime_seconds_turning_at_500_hz']:.2f} s at 500 Hz)")
    lc = p.get("learned_contour")
    if lc:
        lines.append(f"  the longest contour the pil image learns (its contour in flash, capacity "
                     f"{lc['image_capacity_samples']}): {lc['max_learned_samples']} samples "
                     f"({lc['max_learned_seconds']:.2f} s at {lc['grid_rate_hz']} Hz) at "
                     f"{lc['learning_bytes_per_sample']:.2f} B a sample (S + log) beside {lc['fixed_ram_bytes']:.0f} B "
                     f"of fixed RAM and {lc['stack_reserved_bytes']} B of stack")
    lines.append("")
    if len(p["images"]) > 1:
        lines.append(f"  {'image':<18} {'flash B':>9} {'ram B':>8} {'stack rsv':>9} {'stack worst':>11}  heap")
        for name, img in p["images"].items():
            w = img["stack_bytes_worst"]
            lines.append(f"  {name:<18} {img['flash_bytes']:>9} {img['ram_bytes']:>8} "
                         f"{img['stack_reserved_bytes']:>9} {str(w):>11}  {len(img['heap_symbols'])}")
        lines.append("")
    bad = [c for c in p["checks"] if not c["ok"]]
    for c in p["checks"]:
        lines.append(f"  [{'ok' if c['ok'] else 'FAIL'}] {c['image']}: {c['check']} ({c['detail']})")
    lines.append(f"audit: {'FAILED' if bad else 'passed'}")
    return "\n".join(lines)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", help="build folder of the cortex-m4f or cortex-m7 preset")
    ap.add_argument("--source", default=os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
    ap.add_argument("--out", default="out/audit")
    ap.add_argument("--image", help="image to audit (default: pil if built, else the slope probe)")
    ap.add_argument("--probe-build", help="build folder of the slope probes (default: <build>-audit)")
    ap.add_argument("--capacities", default="256;512", help="sample capacities of the slope probe")
    ap.add_argument("--no-slope", action="store_true", help="skip the RAM slope builds")
    ap.add_argument("--heap-probe", help="also build this source as an object in the probe build "
                                         "(the heap scan's own test)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--entry", action="append", default=[], metavar="KEY=REGEX",
                    help="entry of a stack path (servo_tick, learning_update) as a regex on demangled names")
    ap.add_argument("--check", action="store_true", help="exit 1 when a check fails")
    ap.add_argument("--tool-prefix", default="arm-none-eabi-")
    ap.add_argument("--heap-scan", nargs="+", metavar="FILE")
    ap.add_argument("--check-json", metavar="FILE")
    args = ap.parse_args(argv)
    tools = Tools(args.tool_prefix)

    try:
        if args.heap_scan:
            bad = False
            files = []
            for f in args.heap_scan:
                if os.path.isdir(f):
                    for d, _, names in os.walk(f):
                        files += [os.path.join(d, n) for n in sorted(names) if n.endswith((".o", ".obj", ".elf"))]
                else:
                    files.append(f)
            if not files:
                raise AuditError("--heap-scan: no ELF or object file in " + " ".join(args.heap_scan))
            for f in files:
                for h in heap_symbols(tools, f):
                    print(f"{f}: heap symbol {h['symbol']} ({h['kind']}; {h['demangled']})")
                    bad = True
            print("heap scan: " + ("heap symbols found" if bad else "none"))
            return 1 if bad else 0
        if args.check_json:
            with open(args.check_json) as f:
                report = json.load(f)
            global FLASH_SIZE, RAM_SIZE
            part = report.get("part") or {}
            FLASH_SIZE = part.get("flash_bytes", FLASH_SIZE)
            RAM_SIZE = part.get("ram_bytes", RAM_SIZE)
            results = evaluate(report)
            for c in results:
                print(f"[{'ok' if c['ok'] else 'FAIL'}] {c['image']}: {c['check']} ({c['detail']})")
            return 0 if all(c["ok"] for c in results) else 1
        if not args.build:
            ap.error("--build is required")
        return audit(args, tools)
    except AuditError as e:
        print(f"audit: {e}", file=sys.stderr)
        return 2


def audit(args, tools):
    source_root = os.path.abspath(args.source)
    build = os.path.abspath(args.build)
    fw = os.path.join(build, "firmware")
    entries = dict(DEFAULT_ENTRIES)
    for e in args.entry:
        k, _, v = e.partition("=")
        entries[k] = v
    log = []
    images = {}
    maps = sorted(n for n in os.listdir(fw) if n.endswith(".map")) if os.path.isdir(fw) else []
    if maps:
        set_part(os.path.join(fw, maps[0]))
    for name in sorted(os.listdir(fw)) if os.path.isdir(fw) else []:
        if name.endswith(".elf"):
            images[name[:-4]] = audit_image(tools, os.path.join(fw, name), build, source_root, entries)
    if not images:
        raise AuditError(f"no image in {fw}: build the cortex-m4f (or cortex-m7) preset first")

    slope_pil = slope_probe = slope_load = slope_turning = None
    probe_images = {}
    if not args.no_slope:
        args.probe_build = args.probe_build or build + "-audit"
        pbuild, manifest = build_probes(args, source_root, toolchain_of(build, source_root), build)
        probes = [m for m in manifest if m[0] == "probe"]
        if len(probes) >= 2:
            ns = [int(probes[0][1]), int(probes[1][1])]
            slope_probe = slope_of(tools, pbuild, "probe", ns, [probes[0][2], probes[1][2]], args.jobs, log)
            if slope_probe:
                for t, elf in zip([probes[0][2], probes[1][2]], slope_probe["elf"]):
                    probe_images[t] = audit_image(tools, elf, pbuild, source_root, entries)
        for m in manifest:
            if m[0] == "heap":
                ok, out = link(pbuild, [m[2]], args.jobs)
                if not ok:
                    log.append(f"heap probe: build of {m[2]} failed:\n{out[-3000:]}")
        for m in manifest:
            if m[0] == "pil" and slope_pil is None:
                lo, hi = (int(x) for x in m[1].split(":"))
                slope_pil = slope_of(tools, pbuild, "pil", [lo, hi], [m[2], m[3]], args.jobs, log,
                                     shipped_image(build, "pil", "CONTOUR_PIL_CAPACITY", [lo, hi]))
            if m[0] == "load" and slope_load is None:
                lo, hi = (int(x) for x in m[1].split(":"))
                slope_load = slope_of(tools, pbuild, "pil_load", [lo, hi], [m[2], m[3]], args.jobs, log,
                                      shipped_image(build, "pil_load", "CONTOUR_PIL_LOAD_CAPACITY", [lo, hi]))
            if m[0] == "turning" and slope_turning is None:
                lo, hi = (int(x) for x in m[1].split(":"))
                slope_turning = slope_of(tools, pbuild, "pil_load_turning", [lo, hi], [m[2], m[3]], args.jobs, log)

    if args.image:
        primary = images.get(args.image) or probe_images.get(args.image)
        if primary is None:
            raise AuditError(f"no image {args.image} in {fw}")
    elif "pil" in images:
        primary = images["pil"]
    elif probe_images:
        primary = probe_images[sorted(probe_images, key=lambda t: int(t.rsplit("_", 1)[1]))[-1]]
    else:
        primary = images.get("fk_check") or next(iter(images.values()))
    all_images = dict(images)
    all_images.update(probe_images)

    report = dict(primary)
    report["part"] = {"flash_bytes": FLASH_SIZE, "ram_bytes": RAM_SIZE}
    slope = slope_pil if primary["image"] == "pil" and slope_pil else (slope_probe or slope_pil)
    report["ram_bytes_per_sample"] = slope["ram_bytes_per_sample"] if slope else None
    report["ram_slope"] = slope
    report["ram_slope_probe"] = slope_probe
    report["ram_slope_pil"] = slope_pil
    report["ram_slope_pil_load"] = slope_load
    report["ram_slope_pil_load_turning"] = slope_turning
    report["runtime_contour"] = runtime_contour(images.get("pil_load"), slope_pil, slope_load, slope_turning,
                                                cache_value(build, "CONTOUR_PIL_LOAD_CAPACITY"),
                                                cache_value(build, "CONTOUR_PIL_LOAD_TURNING") or 0)
    report["learned_contour"] = learned_contour(images.get("pil"), slope_pil, cache_value(build, "CONTOUR_PIL_CAPACITY"),
                                                cache_value(build, "CONTOUR_PIL_GRID_RATE_HZ"))
    report["max_learned_samples"] = report["learned_contour"]["max_learned_samples"] if report["learned_contour"] else None
    for key in ("ram_bytes_per_runtime_sample", "max_runtime_samples", "ram_bytes_per_turning_runtime_sample",
                "max_runtime_samples_turning"):
        report[key] = report["runtime_contour"][key] if report["runtime_contour"] else None
    report["images"] = {n: {k: img[k] for k in (
        "elf", "flash_bytes", "ram_bytes", "stack_reserved_bytes", "flash_bytes_by_module", "ram_bytes_by_module",
        "stack_bytes_servo_tick", "stack_bytes_learning_update", "stack_bytes_main", "stack_bytes_worst",
        "stack_paths", "heap_symbols")} for n, img in all_images.items()}
    report["checks"] = evaluate(report)
    if slope is None and not args.no_slope:
        report["checks"].append({"image": primary["image"], "check": "RAM slope measured", "ok": False,
                                 "detail": "; ".join(log)[-2000:]})
    report["ok"] = all(c["ok"] for c in report["checks"])
    report["log"] = log

    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "audit.json"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")
    text = table(report)
    with open(os.path.join(args.out, "audit.txt"), "w") as f:
        f.write(text + "\n")
    print(text)
    print(f"wrote {os.path.join(args.out, 'audit.json')}")
    for l in log:
        print("note: " + l, file=sys.stderr)
    return 1 if args.check and not report["ok"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
