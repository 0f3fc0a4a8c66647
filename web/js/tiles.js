// Optional map tiles under the plan view, for operators who have a tile server (slippy-map {z}/{x}/{y} URLs).
// Local NE metres are placed about the geodetic origin with a flat-earth approximation, fine over a field.

const EARTH_RADIUS = 6378137;
const MAX_TILES = 64;

function neToLatLon(n, e, lat0, lon0) {
  const lat = lat0 + (n / EARTH_RADIUS) * (180 / Math.PI);
  const lon = lon0 + (e / (EARTH_RADIUS * Math.cos((lat0 * Math.PI) / 180))) * (180 / Math.PI);
  return [lat, lon];
}

function latLonToNe(lat, lon, lat0, lon0) {
  return [((lat - lat0) * Math.PI / 180) * EARTH_RADIUS,
    ((lon - lon0) * Math.PI / 180) * EARTH_RADIUS * Math.cos((lat0 * Math.PI) / 180)];
}

/** Web-Mercator tile coordinates (fractional) of a latitude/longitude at zoom z. */
export function tileXY(lat, lon, z) {
  const n = 2 ** z, rad = (lat * Math.PI) / 180;
  return [((lon + 180) / 360) * n, ((1 - Math.asinh(Math.tan(rad)) / Math.PI) / 2) * n];
}

function tileLatLon(x, y, z) {
  const n = 2 ** z;
  return [(Math.atan(Math.sinh(Math.PI * (1 - (2 * y) / n))) * 180) / Math.PI, (x / n) * 360 - 180];
}

class TileLayer {
  constructor() { this.cache = new Map(); }

  image(url, onLoad) {
    let img = this.cache.get(url);
    if (!img) {
      img = new Image();
      img.onload = onLoad;
      img.src = url;
      this.cache.set(url, img);
      if (this.cache.size > 512) this.cache.delete(this.cache.keys().next().value);
    }
    return img;
  }

  /** Draw the tiles covering the view; `onLoad` asks for a redraw when one arrives. */
  draw(g, view, { url, lat, lon }, onLoad) {
    if (!Number.isFinite(lat) || !Number.isFinite(lon)) return;
    const { w, h } = view.size;
    const metresPerPx = 1 / view.scale;
    const z = Math.max(0, Math.min(21, Math.round(Math.log2((156543.03 * Math.cos((lat * Math.PI) / 180)) / metresPerPx))));
    const [nTop, eLeft] = view.toWorld(0, 0), [nBottom, eRight] = view.toWorld(w, h);
    const [x0, y0] = tileXY(...neToLatLon(nTop, eLeft, lat, lon), z);
    const [x1, y1] = tileXY(...neToLatLon(nBottom, eRight, lat, lon), z);
    if ((Math.floor(x1) - Math.floor(x0) + 1) * (Math.floor(y1) - Math.floor(y0) + 1) > MAX_TILES) return;
    for (let tx = Math.floor(x0); tx <= Math.floor(x1); tx++) {
      for (let ty = Math.floor(y0); ty <= Math.floor(y1); ty++) {
        const img = this.image(url.replace("{z}", z).replace("{x}", tx).replace("{y}", ty), onLoad);
        if (!img.complete || !img.naturalWidth) continue;
        const [sx0, sy0] = view.toScreen(...latLonToNe(...tileLatLon(tx, ty, z), lat, lon));
        const [sx1, sy1] = view.toScreen(...latLonToNe(...tileLatLon(tx + 1, ty + 1, z), lat, lon));
        g.drawImage(img, sx0, sy0, sx1 - sx0, sy1 - sy0);
      }
    }
  }
}

export const tileLayer = new TileLayer();
