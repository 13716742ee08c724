"""The Help menu's pages: the shortcut sheet (made from the window's own actions) and a short
walkthrough of a style transfer. Plain rich text; no Qt objects are made here."""

from __future__ import annotations

from html import escape

import stylecomp

MOUSE = (
    ("Left-drag in a view", "orbit the camera"),
    ("Right- or middle-drag", "pan"),
    ("Wheel", "zoom"),
    ("Double-click a view", "maximise it over the grid; again to return"),
    ("Drop BVH files on a clip's view", "replace that clip (two files: a new pair)"),
    ("Click the Amount groove", "jump the amount there"),
    ("Drag the white line in the curves", "scrub"),
)

WALKTHROUGH = """
<h3>How to transfer a style</h3>
<ol>
<li><b>Open two clips</b> (File &gt; Open, or drop them on the window): <i>A</i>, the motion
to keep (a walk), and <i>B</i>, the one with the style you want (a sneak). Both need the
same skeleton.</li>
<li><b>Find the style.</b> The component tiles show what each component does over the
mean pose (the ghost); glowing joints are the ones it moves, the caption names the body parts
and says <i>posture</i> when the component tells the two clips apart. The one marked
&#9733; is suggested as the style. Use <i>exaggerate</i> on a tile to see it better.</li>
<li><b>Tick the style components</b> in their tiles (the suggestion is ticked for you).</li>
<li><b>Choose the direction</b> under Transfer: A gets B's style, the other way, or both.</li>
<li><b>Drag Amount</b>: 0 is the base unchanged, 1 the full style, above 1 exaggerates.
The result tile plays the base's timing and path with the style; its ghost is the base.</li>
<li><b>Check the report</b> under Transfer (posture closer to the style, feet, bones) and
play it through (Space).</li>
<li><b>Export</b> the result as BVH (Ctrl+E) under the name you type, or every result at once
(Ctrl+Shift+E). Save the session (Ctrl+S) to come back to it.</li>
</ol>
<p>Nothing ticked looks right? Try more components (Decomposition), <i>Try another guess</i>,
or apply the style to the upper or lower body only (Body).</p>
<p><b>A style for a third clip</b> (the paper's clumsy run): open two clips with the same
content, a normal walk as <i>A</i> and an old walk as <i>B</i>, then a run under <i>Apply
to</i> (Clips). The tile <i>C with A&rarr;B's style</i> is the run with the change from A to
B; it exports like the other results.</p>
"""


def shortcuts_html(actions) -> str:
    """A table of every action with a shortcut, then the mouse gestures."""
    rows = []
    for action in actions:
        keys = [k.toString() for k in action.shortcuts() if not k.isEmpty()]
        if keys:
            name = action.text().replace("&", "").rstrip("\u2026")
            rows.append(f"<tr><td><b>{escape(' / '.join(keys))}</b></td><td>{escape(name)}</td></tr>")
    mouse = "".join(f"<tr><td><b>{escape(k)}</b></td><td>{escape(v)}</td></tr>" for k, v in MOUSE)
    return (
        f"<h3>Keyboard</h3><table cellspacing='6'>{''.join(rows)}</table>"
        f"<h3>Mouse</h3><table cellspacing='6'>{mouse}</table>"
    )


def about_html() -> str:
    return (
        f"<h3>stylecomp {escape(getattr(stylecomp, '__version__', ''))}</h3>"
        "<p>Style transfer between motion-capture clips, after <i>Style Components</i> (Shapiro, "
        "Cao and Faloutsos, Graphics Interface 2006).</p>"
    )
