(() => {
  const article = document.querySelector('.bd-article') || document.body;
  const footer = document.querySelector('.prev-next-area');
  const roots = [article, footer].filter(Boolean);
  const style = el => getComputedStyle(el);
  const scrolls = el => ['auto', 'scroll'].includes(style(el).overflowX);
  const clips = el => ['hidden', 'clip'].includes(style(el).overflowX);
  const describe = el => {
    const cls = (typeof el.className === 'string' ? el.className : (el.className.baseVal || ''))
        .trim().split(/\s+/).filter(Boolean).slice(0, 2).join('.');
    const text = (el.textContent || '').trim().replace(/\s+/g, ' ').slice(0, 50);
    return `${el.tagName.toLowerCase()}${cls ? '.' + cls : ''} "${text}"`;
  };
  const bad = new Set();
  const found = [];
  for (const root of roots) {
    const rootBox = root.getBoundingClientRect();
    for (const el of root.querySelectorAll('*')) {
      if (el.closest('mjx-assistive-mml, .visually-hidden, .sr-only, script, style')) continue;
      const r = el.getBoundingClientRect();
      if (r.width === 0 || r.height === 0) continue;
      const s = style(el);
      if (s.visibility === 'hidden' || s.display === 'none') continue;
      let a = el.parentElement;
      while (a && a !== root && !scrolls(a) && !clips(a)) a = a.parentElement;
      const box = a ? a.getBoundingClientRect() : rootBox;
      const inScroller = a && a !== root && scrolls(a);
      const cutRight = !inScroller && r.right > box.right + 1;
      const cutLeft = r.left < box.left - 1;
      if (cutRight || cutLeft) {
        let p = el.parentElement, reported = false;
        while (p) { if (bad.has(p)) { reported = true; break; } p = p.parentElement; }
        bad.add(el);
        if (!reported) found.push(`${describe(el)} ${cutLeft ? 'left' : 'right'} by ` +
            `${Math.round(cutLeft ? box.left - r.left : r.right - box.right)} px in ` +
            `${a ? describe(a) : 'page'}`);
      }
    }
  }
  // figures shown at less than 60 % of their width: their text is too small
  // to read (thumbnails of the gallery aside)
  const shrunk = Array.from(article.querySelectorAll('img'))
    .filter(i => i.naturalWidth > 0 && !i.closest('.sphx-glr-thumbcontainer'))
    .map(i => [i.getAttribute('src'), i.naturalWidth, i.getBoundingClientRect().width])
    .filter(([src, natural, shown]) => shown > 0 && shown < 0.6 * natural)
    .map(([src, natural, shown]) => `${src} shown at ${Math.round(shown)} px of its ${natural}`);
  const doc = document.documentElement;
  return {width: doc.clientWidth, page_scrolls: doc.scrollWidth > doc.clientWidth + 1,
          overflowing: found.slice(0, 20), n_overflowing: found.length, shrunk: shrunk};
})()
